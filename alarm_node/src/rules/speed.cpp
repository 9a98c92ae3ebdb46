// speed: ground speed above speed_mps; it ends below speed_mps - hysteresis.
#include <algorithm>
#include <cmath>

#include "rules/rule.hpp"

namespace panoptes::alarm {
namespace {

class Speed final : public Rule {
 public:
  explicit Speed(RuleParts parts) : Rule(std::move(parts)) {}

 private:
  std::vector<Alarm> evaluate(const StepInput& in) override {
    std::vector<Alarm> out;
    const double limit = config_.speed_mps();
    const double low = std::max(0.0, limit - config_.hysteresis());
    for (const std::size_t i : in.slots.present()) {
      const Slot& s = in.slots[i];
      Cause& c = targets_[i];
      const double v2 = s.velocity.x * s.velocity.x + s.velocity.y * s.velocity.y;
      const bool cond = c.condition ? v2 >= low * low : v2 > limit * limit;
      if (!cond && c.idle()) continue;
      const double v = std::sqrt(v2);
      auto change = life_.advance(c, {s.id, nullptr}, cond, false, in.t, "slowed down", mayRaise(in, i, true),
                                  [&](Alarm& a) {
                                    fillTarget(a, s, in.options);
                                    a.evidence.value = v;
                                    a.evidence.threshold = limit;
                                    a.message = "target " + std::to_string(s.id) + " moving at " + oneDecimal(v) +
                                                " m/s (limit " + oneDecimal(limit) + " m/s)";
                                  });
      if (change) out.push_back(std::move(*change));
    }
    return out;
  }
};

}  // namespace

std::unique_ptr<Rule> speedRule(RuleParts parts) { return std::make_unique<Speed>(std::move(parts)); }

}  // namespace panoptes::alarm
