#pragma once
// The alarm lifecycle of one rule (engine.hpp, "Every rule"): the condition
// must hold debounce_s before RAISED; while active, UPDATED at most every
// update_period_s (at once when the evidence changed); CLEARED when the
// condition ends, then no RAISED of the same cause for cooldown_s; outside
// the rule's schedule nothing is raised. Every call returns the messages it
// made, in order; the rule evaluators (rules/) collect them.

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "panoptes/alarm/types.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::alarm {

// One possible alarm (a rule and a target, zone or camera) and its state.
struct Cause {
  bool condition = false;        // the rule's condition held at the last step
  Nanos condition_since = 0;     // since when, without a break
  Nanos cooldown_until = std::numeric_limits<Nanos>::min();  // no RAISED before this
  Nanos last_update_ns = 0;
  std::unique_ptr<Alarm> alarm;  // the active alarm, if any
  bool idle() const { return !condition && !alarm; }
};

// What a cause is, for alarm ids: a target ("t<id>"), or a zone or camera id.
struct CauseKey {
  std::uint64_t target_id = 0;
  const std::string* name = nullptr;  // zone or camera id; null: a target
  std::string str() const { return name ? *name : "t" + std::to_string(target_id); }
};

// What every alarm of a rule carries, and the rule's timing.
struct RuleInfo {
  std::string id;
  std::string kind_name;         // Alarm::rule_kind
  Severity severity = Severity::Warning;
  std::string place_id;          // zone or tripwire id (Alarm::zone_id)
  Nanos debounce = 0;
  Nanos cooldown = 0;
  Nanos update_period = 0;       // EngineOptions::update_period_s
};

class Lifecycle {
 public:
  explicit Lifecycle(RuleInfo rule) : rule_(std::move(rule)) {}
  const RuleInfo& rule() const { return rule_; }

  // Inside the rule's schedule at this step? (closing it: the caller clears
  // the active alarms, reason "outside schedule").
  bool open() const { return open_; }
  void setOpen(bool open) { open_ = open; }

  // One step of a lasting condition. `may_raise()` is asked only when a
  // RAISED is otherwise due; `fill(alarm)` writes the evidence and message
  // of a RAISED or UPDATED. Returns the message of the change, if any.
  template <class MayRaise, class Fill>
  std::optional<Alarm> advance(Cause& c, const CauseKey& key, bool condition, bool evidence_changed, Nanos t,
                               const char* end_reason, MayRaise&& may_raise, Fill&& fill);
  // A momentary event (tripwire crossing, target lost): RAISED and CLEARED
  // at once, or nothing outside the schedule or in the cause's cooldown.
  template <class Fill>
  std::vector<Alarm> fire(Cause& c, const CauseKey& key, Nanos t, Fill&& fill);
  // Ends the cause's active alarm (it has one); the cooldown starts.
  // `reason` empty: a momentary alarm, its message stays as it was.
  Alarm clear(Cause& c, Nanos t, const char* reason) const;

 private:
  // The cause's new active alarm, RAISED at t, before its evidence.
  Alarm& start(Cause& c, const CauseKey& key, Nanos t) const;

  RuleInfo rule_;
  bool open_ = true;
};

template <class MayRaise, class Fill>
std::optional<Alarm> Lifecycle::advance(Cause& c, const CauseKey& key, bool condition, bool evidence_changed,
                                        Nanos t, const char* end_reason, MayRaise&& may_raise, Fill&& fill) {
  if (!condition) {
    c.condition = false;
    if (c.alarm) return clear(c, t, end_reason);
    return std::nullopt;
  }
  if (!c.condition) {
    c.condition = true;
    c.condition_since = t;
  }
  if (!c.alarm) {
    if (!open_ || t - c.condition_since < rule_.debounce || t < c.cooldown_until || !may_raise()) {
      return std::nullopt;
    }
    Alarm& a = start(c, key, t);
    fill(a);
    return a;
  }
  if (!evidence_changed && t - c.last_update_ns < rule_.update_period) return std::nullopt;
  Alarm& a = *c.alarm;
  a.state = AlarmState::Updated;
  a.time_ns = t;
  ++a.update_count;
  fill(a);
  c.last_update_ns = t;
  return a;
}

template <class Fill>
std::vector<Alarm> Lifecycle::fire(Cause& c, const CauseKey& key, Nanos t, Fill&& fill) {
  if (!open_ || t < c.cooldown_until) return {};
  Alarm& a = start(c, key, t);
  fill(a);
  std::vector<Alarm> out{a};
  out.push_back(clear(c, t, ""));
  return out;
}

}  // namespace panoptes::alarm
