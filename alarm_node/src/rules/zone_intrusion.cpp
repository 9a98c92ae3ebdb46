// zone_intrusion: a target in the zone (ZoneMembers' hysteresis) raises
// after debounce_s and clears when it leaves.
#include "rules/zone_rule.hpp"

namespace panoptes::alarm {
namespace {

class ZoneIntrusion final : public ZoneRule {
 public:
  using ZoneRule::ZoneRule;

 private:
  std::vector<Alarm> evaluate(const StepInput& in) override {
    return eachTarget(
        in, "left the zone",
        [&](std::size_t i, const Slot& s, const Cause&) { return members_.update(i, s.pos, in.t); },
        [&](Alarm& a, std::size_t, const Slot& s) {
          fillTarget(a, s, in.options);
          a.message = "target " + std::to_string(s.id) + " in zone '" + life_.rule().place_id + "'";
        });
  }
};

}  // namespace

std::unique_ptr<Rule> zoneIntrusionRule(RuleParts parts, Polygon zone) {
  return std::make_unique<ZoneIntrusion>(std::move(parts), std::move(zone));
}

}  // namespace panoptes::alarm
