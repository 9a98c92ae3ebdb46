// tripwire: a target's step across the segment a-b, in the rule's
// direction, confirmed debounce_s later beyond the band of +-hysteresis/2
// around the line; a momentary alarm (RAISED and CLEARED at once).
#include <cmath>

#include "rules/rule.hpp"

namespace panoptes::alarm {
namespace {

// Segment::signedDistance with the normal computed once.
struct Line {
  Vec2 a;
  Vec2 normal;  // unit, pointing to the left of a->b
  explicit Line(const Segment& s) : a(s.a) {
    const double len = s.length();
    normal = len > 0 ? Vec2{-(s.b.y - s.a.y) / len, (s.b.x - s.a.x) / len} : Vec2{};
  }
  double signedDistance(Vec2 p) const { return (p.x - a.x) * normal.x + (p.y - a.y) * normal.y; }
};

// A target's side of the line.
struct Sides {
  int last = 0;       // confirmed side, +1 left of a->b, -1 right, 0 unknown
  int pending = 0;    // side of a crossing awaiting debounce
  Nanos pending_since = 0;
};

const char* directionName(int to_side) { return to_side < 0 ? "a_to_b" : "b_to_a"; }

class Tripwire final : public Rule {
 public:
  Tripwire(RuleParts parts, Segment wire) : Rule(std::move(parts)), wire_(wire), line_(wire) {}

 private:
  Keeps keeps() const override { return Keeps::Nothing; }  // momentary
  std::vector<Alarm> evaluate(const StepInput& in) override {
    std::vector<Alarm> out;
    for (const std::size_t i : in.slots.present()) {
      for (Alarm& a : cross(in, i)) out.push_back(std::move(a));
    }
    return out;
  }

  // The side a target is on is "confirmed" once it is beyond the band of
  // +-hysteresis/2 around the line (or at first sight). A crossing of the
  // segment away from the confirmed side is pending until, debounce_s
  // later, the target is beyond the band on the new side; coming back
  // beyond the band on the old side cancels it.
  std::vector<Alarm> cross(const StepInput& in, std::size_t i) {
    Sides& st = sides_[i];
    const Slot& s = in.slots[i];
    const double d = line_.signedDistance(s.pos);
    const int side = (d > 0) - (d < 0);
    const double half_band = config_.hysteresis() / 2;
    const int banded = d > half_band ? 1 : d < -half_band ? -1 : 0;
    if (st.pending != 0) {
      if (banded == -st.pending) {
        st.pending = 0;  // went back before the crossing was confirmed
      } else if (banded == st.pending && in.t - st.pending_since >= life_.rule().debounce &&
                 targetMayRaise(in, i, nullptr)) {
        const int to = st.pending;
        st.pending = 0;
        st.last = to;
        return life_.fire(targets_[i], {s.id, nullptr}, in.t, [&](Alarm& a) {
          fillTarget(a, s, in.options);
          a.evidence.direction = directionName(to);
          a.evidence.value = std::hypot(s.velocity.x, s.velocity.y);
          a.message = "target " + std::to_string(s.id) + " crossed tripwire '" + life_.rule().place_id + "' " +
                      directionName(to);
        });
      }
      return {};
    }
    if (st.last == 0) {
      st.last = side;  // first sight (0 only exactly on the line)
      return {};
    }
    if (side == -st.last && s.has_prev && wire_.intersects(s.prev_pos, s.pos)) {
      const config::Direction dir = side < 0 ? config::A_TO_B : config::B_TO_A;
      if (config_.direction() == config::DIRECTION_ANY || config_.direction() == dir) {
        st.pending = side;
        st.pending_since = in.t;
      } else if (banded == side) {
        st.last = side;  // crossed the other way: no alarm for this rule
      }
    } else if (banded == -st.last) {
      st.last = banded;  // went round the segment's end
    }
    return {};
  }
  void resizeTargets(std::size_t slots) override { sides_.resize(slots); }
  void forget(std::size_t slot) override { sides_[slot] = Sides{}; }

  Segment wire_;
  Line line_;                 // the same, with its normal precomputed
  std::vector<Sides> sides_;  // by slot
};

}  // namespace

std::unique_ptr<Rule> tripwireRule(RuleParts parts, Segment wire) {
  return std::make_unique<Tripwire>(std::move(parts), wire);
}

}  // namespace panoptes::alarm
