// loitering: a target in the zone (ZoneMembers' hysteresis) longer than
// dwell_s; the evidence value is the dwell so far.
#include "rules/zone_rule.hpp"

namespace panoptes::alarm {
namespace {

class Loitering final : public ZoneRule {
 public:
  Loitering(RuleParts parts, Polygon zone)
      : ZoneRule(std::move(parts), std::move(zone)), dwell_(fromSeconds(config_.dwell_s())) {}

 private:
  std::vector<Alarm> evaluate(const StepInput& in) override {
    return eachTarget(
        in, "left the zone",
        [&](std::size_t i, const Slot& s, const Cause&) {
          return members_.update(i, s.pos, in.t) && in.t - members_[i].since >= dwell_;
        },
        [&](Alarm& a, std::size_t i, const Slot& s) {
          fillTarget(a, s, in.options);
          const double dwell = toSeconds(in.t - members_[i].since);
          a.evidence.value = dwell;
          a.evidence.threshold = config_.dwell_s();
          a.message = "target " + std::to_string(s.id) + " loitering in zone '" + life_.rule().place_id + "' for " +
                      oneDecimal(dwell) + " s (limit " + oneDecimal(config_.dwell_s()) + " s)";
        });
  }

  // The dwell it reported in its last message was counted from its entry.
  Nanos memberSince(const Alarm& a) const override { return a.time_ns - fromSeconds(a.evidence.value); }

  Nanos dwell_;
};

}  // namespace

std::unique_ptr<Rule> loiteringRule(RuleParts parts, Polygon zone) {
  return std::make_unique<Loitering>(std::move(parts), std::move(zone));
}

}  // namespace panoptes::alarm
