// loitering: a target in the zone (ZoneMembers' hysteresis) longer than
// dwell_s; the evidence value is the dwell so far.
#include "rules/rule.hpp"
#include "rules/zone_members.hpp"

namespace panoptes::alarm {
namespace {

class Loitering final : public Rule {
 public:
  Loitering(RuleParts parts, Polygon zone)
      : Rule(std::move(parts)),
        members_(std::move(zone), config_.hysteresis()),
        dwell_(fromSeconds(config_.dwell_s())) {}

 private:
  std::vector<Alarm> evaluate(const StepInput& in) override {
    std::vector<Alarm> out;
    for (const std::size_t i : in.slots.present()) {
      const Slot& s = in.slots[i];
      Cause& c = targets_[i];
      const bool inside = members_.update(i, s.pos, in.t);
      const Nanos since = members_[i].since;
      const bool cond = inside && in.t - since >= dwell_;
      if (!cond && c.idle()) continue;
      auto change = life_.advance(c, {s.id, nullptr}, cond, false, in.t, "left the zone", mayRaise(in, i, true),
                                  [&](Alarm& a) {
                                    fillTarget(a, s, in.options);
                                    const double dwell = toSeconds(in.t - since);
                                    a.evidence.value = dwell;
                                    a.evidence.threshold = config_.dwell_s();
                                    a.message = "target " + std::to_string(s.id) + " loitering in zone '" +
                                                life_.rule().place_id + "' for " + oneDecimal(dwell) +
                                                " s (limit " + oneDecimal(config_.dwell_s()) + " s)";
                                  });
      if (change) out.push_back(std::move(*change));
    }
    return out;
  }
  void resizeTargets(std::size_t slots) override { members_.resize(slots); }
  void forget(std::size_t slot) override { members_.forget(slot); }

  ZoneMembers members_;
  Nanos dwell_;
};

}  // namespace

std::unique_ptr<Rule> loiteringRule(RuleParts parts, Polygon zone) {
  return std::make_unique<Loitering>(std::move(parts), std::move(zone));
}

}  // namespace panoptes::alarm
