// zone_intrusion: a target in the zone (ZoneMembers' hysteresis) raises
// after debounce_s and clears when it leaves.
#include "rules/rule.hpp"
#include "rules/zone_members.hpp"

namespace panoptes::alarm {
namespace {

class ZoneIntrusion final : public Rule {
 public:
  ZoneIntrusion(RuleParts parts, Polygon zone)
      : Rule(std::move(parts)), members_(std::move(zone), config_.hysteresis()) {}

 private:
  std::vector<Alarm> evaluate(const StepInput& in) override {
    std::vector<Alarm> out;
    for (const std::size_t i : in.slots.present()) {
      const Slot& s = in.slots[i];
      Cause& c = targets_[i];
      const bool inside = members_.update(i, s.pos, in.t);
      if (!inside && c.idle()) continue;
      auto change = life_.advance(c, {s.id, nullptr}, inside, false, in.t, "left the zone", mayRaise(in, i, true),
                                  [&](Alarm& a) {
                                    fillTarget(a, s, in.options);
                                    a.message = "target " + std::to_string(s.id) + " in zone '" +
                                                life_.rule().place_id + "'";
                                  });
      if (change) out.push_back(std::move(*change));
    }
    return out;
  }
  void resizeTargets(std::size_t slots) override { members_.resize(slots); }
  void forget(std::size_t slot) override { members_.forget(slot); }

  ZoneMembers members_;
};

}  // namespace

std::unique_ptr<Rule> zoneIntrusionRule(RuleParts parts, Polygon zone) {
  return std::make_unique<ZoneIntrusion>(std::move(parts), std::move(zone));
}

}  // namespace panoptes::alarm
