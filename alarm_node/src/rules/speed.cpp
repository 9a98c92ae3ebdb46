// speed: ground speed above speed_mps; it ends below speed_mps - hysteresis.
#include <algorithm>
#include <cmath>

#include "rules/rule.hpp"

namespace panoptes::alarm {
namespace {

double groundSpeed2(const Slot& s) { return s.velocity.x * s.velocity.x + s.velocity.y * s.velocity.y; }

class Speed final : public Rule {
 public:
  explicit Speed(RuleParts parts) : Rule(std::move(parts)) {}

 private:
  std::vector<Alarm> evaluate(const StepInput& in) override {
    const double limit = config_.speed_mps();
    const double low = std::max(0.0, limit - config_.hysteresis());
    return eachTarget(
        in, "slowed down",
        [&](std::size_t, const Slot& s, const Cause& c) {
          const double v2 = groundSpeed2(s);
          return c.condition ? v2 >= low * low : v2 > limit * limit;
        },
        [&](Alarm& a, std::size_t, const Slot& s) {
          const double v = std::sqrt(groundSpeed2(s));
          fillTarget(a, s, in.options);
          a.evidence.value = v;
          a.evidence.threshold = limit;
          a.message = "target " + std::to_string(s.id) + " moving at " + oneDecimal(v) + " m/s (limit " +
                      oneDecimal(limit) + " m/s)";
        });
  }
};

}  // namespace

std::unique_ptr<Rule> speedRule(RuleParts parts) { return std::make_unique<Speed>(std::move(parts)); }

}  // namespace panoptes::alarm
