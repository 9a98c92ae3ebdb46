#pragma once
// The rules on a zone (zone_intrusion, loitering, crowding, target_lost):
// which targets are in it, with hysteresis. A target is in when its
// position is inside the polygon, and out when it is more than `hysteresis`
// metres outside it.

#include <cstddef>
#include <vector>

#include "panoptes/alarm/geometry.hpp"
#include "rules/rule.hpp"
#include "slots.hpp"

namespace panoptes::alarm {

struct Membership {
  bool inside = false;
  Nanos since = 0;   // in since
};

class ZoneMembers {
 public:
  ZoneMembers(Polygon zone, double hysteresis) : zone_(std::move(zone)), hysteresis_(hysteresis) {}
  // The target at `slot` is at p at t; true while it is in. (Inline: every
  // zone rule calls it for every target at every step.)
  bool update(std::size_t slot, Vec2 p, Nanos t) {
    Membership& m = members_[slot];
    if (!m.inside) {
      if (zone_.contains(p)) m = {true, t};
    } else if (!zone_.nearBox(p, hysteresis_) || (!zone_.contains(p) && zone_.distanceToEdge(p) > hysteresis_)) {
      m.inside = false;
    }
    return m.inside;
  }
  const Membership& operator[](std::size_t slot) const { return members_[slot]; }
  void resize(std::size_t slots) { members_.resize(slots); }
  // Restart: the target at `slot` has been in since `since`.
  void seed(std::size_t slot, Nanos since) { members_[slot] = {true, since}; }
  void forget(std::size_t slot) { members_[slot] = Membership{}; }

 private:
  Polygon zone_;
  double hysteresis_;
  std::vector<Membership> members_;  // by slot
};

// A rule whose targets are the members of its zone.
class ZoneRule : public Rule {
 public:
  ZoneRule(RuleParts parts, Polygon zone)
      : Rule(std::move(parts)), members_(std::move(zone), config_.hysteresis()) {}

 protected:
  void resizeTargets(std::size_t slots) override { members_.resize(slots); }
  void forget(std::size_t slot) override { members_.forget(slot); }
  // A restored alarm of a target in the zone: it is a member since its
  // condition began (memberSince), so the zone's hysteresis applies as if
  // the node had never stopped.
  void restoreTarget(std::size_t slot, const Alarm& a) override { members_.seed(slot, memberSince(a)); }
  virtual Nanos memberSince(const Alarm& a) const { return a.raised_time_ns - life_.rule().debounce; }

  ZoneMembers members_;
};

}  // namespace panoptes::alarm
