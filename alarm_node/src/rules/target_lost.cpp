// target_lost: a target that was in the zone (ZoneMembers' hysteresis) for
// at least debounce_s is gone (deleted, or absent longer than
// EngineOptions::absent_grace_s); a momentary alarm.
#include "rules/zone_rule.hpp"

namespace panoptes::alarm {
namespace {

class TargetLost final : public ZoneRule {
 public:
  using ZoneRule::ZoneRule;

 private:
  Keeps keeps() const override { return Keeps::Nothing; }  // momentary
  std::vector<Alarm> evaluate(const StepInput& in) override {
    for (const std::size_t i : in.slots.present()) members_.update(i, in.slots[i].pos, in.t);
    return {};
  }
  std::vector<Alarm> raiseWhenGone(const StepInput& in, std::size_t slot) override {
    const Slot& s = in.slots[slot];
    const Membership& m = members_[slot];
    if (!m.inside || s.last_seen - m.since < life_.rule().debounce) return {};
    return life_.fire(targets_[slot], {s.id, nullptr}, in.t, [&](Alarm& a) {
      fillTarget(a, s, in.options);
      a.evidence.value = toSeconds(s.last_seen - m.since);
      a.message = "target " + std::to_string(s.id) + " lost in zone '" + life_.rule().place_id + "'";
    });
  }
};

}  // namespace

std::unique_ptr<Rule> targetLostRule(RuleParts parts, Polygon zone) {
  return std::make_unique<TargetLost>(std::move(parts), std::move(zone));
}

}  // namespace panoptes::alarm
