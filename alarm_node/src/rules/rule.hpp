#pragma once
// A rule of the site as the engine runs it: one class per rule kind, each
// in its own file (zone_intrusion.cpp, tripwire.cpp, ...), with its own
// per-target state on the slot table (slots.hpp) and its alarms on the
// lifecycle (lifecycle.hpp). Every call returns the messages it made, in
// order. The semantics of each kind: panoptes/alarm/engine.hpp.

#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "lifecycle.hpp"
#include "panoptes/alarm/engine.hpp"
#include "panoptes/alarm/geometry.hpp"
#include "panoptes/alarm/schedule.hpp"
#include "panoptes/config/rules.pb.h"
#include "slots.hpp"

namespace panoptes::alarm {

// What a rule sees of a step.
struct StepInput {
  Nanos t = 0;
  const SlotTable& slots;                                  // present(): this step's targets
  const std::map<std::string, Nanos>& camera_last_seen;    // every camera seen so far
  Nanos first_step_ns = 0;                                 // a camera never seen is silent since
  const EngineOptions& options;
  bool has_targets = false;                                // step(): this step's targets are known (not a tick)
  Nanos first_targets_ns = 0;                              // the first step with targets (restore's grace)
};

// What every rule has.
struct RuleParts {
  RuleInfo info;
  DailySchedule schedule;
  config::Rule config;   // as checkAlarmRules accepted it
};

class Rule {
 public:
  virtual ~Rule() = default;
  Rule(const Rule&) = delete;
  Rule& operator=(const Rule&) = delete;

  // The schedule at this step's local time; a rule that closes clears its
  // active alarms ("outside schedule").
  std::vector<Alarm> schedule(LocalTime local, Nanos t);
  // The rule on this step's targets (or cameras).
  std::vector<Alarm> step(const StepInput& in);
  // The target at `slot` is gone (deleted or vanished): its active alarm
  // ends ("target gone"), then what the kind raises for it (target_lost);
  // its state is forgotten, the slot may be reused.
  std::vector<Alarm> targetGone(const StepInput& in, std::size_t slot);
  // The latest message of each active alarm (restored ones not yet judged too).
  std::vector<Alarm> activeAlarms() const;
  const RuleInfo& info() const { return life_.rule(); }

  // Restart (Engine::restore): takes an alarm of this rule that was active,
  // of `cause` ("t<id>", a zone or camera id); it waits until a step can
  // judge it (engine.hpp, Restart). False when this rule has no such cause
  // (a momentary kind, a zone or camera it does not watch).
  bool adopt(Alarm alarm, const std::string& cause);
  // A restored alarm that cannot go on, CLEARED at t with `reason`.
  static Alarm endRestored(Alarm alarm, Nanos t, const std::string& reason);

 protected:
  // What a kind keeps active alarms of: each target's, named ones (crowding:
  // its zone, judged on a step with targets; camera_health: cameras, judged
  // on any step), or none (momentary alarms).
  enum class Keeps { PerTarget, NamedOnTargets, Named, Nothing };
  virtual Keeps keeps() const { return Keeps::PerTarget; }
  virtual bool watches(const std::string& /*name*/) const { return true; }
  // The kind's own state for a restored alarm put back on its target at
  // `slot` (zone membership) or on its name (camera silence).
  virtual void restoreTarget(std::size_t /*slot*/, const Alarm& /*alarm*/) {}
  virtual void restoreNamed(const std::string& /*name*/, const Alarm& /*alarm*/) {}

  explicit Rule(RuleParts parts)
      : config_(std::move(parts.config)), life_(std::move(parts.info)), schedule_(std::move(parts.schedule)) {}

  virtual std::vector<Alarm> evaluate(const StepInput& in) = 0;
  // The kind's own per-target state follows the slot table's size...
  virtual void resizeTargets(std::size_t /*slots*/) {}
  // ...and forgets a gone target.
  virtual void forget(std::size_t /*slot*/) {}
  // What the kind raises for a target that goes (target_lost).
  virtual std::vector<Alarm> raiseWhenGone(const StepInput& /*in*/, std::size_t /*slot*/) { return {}; }

  // A lasting condition of each present target (zone_intrusion, loitering,
  // speed): `holds(slot, target, cause)` at this step, `fill(alarm, slot,
  // target)` for its RAISED and UPDATED; the near-duplicate test applies.
  template <class Holds, class Fill>
  std::vector<Alarm> eachTarget(const StepInput& in, const char* end_reason, Holds&& holds, Fill&& fill) {
    std::vector<Alarm> out;
    for (const std::size_t i : in.slots.present()) {
      const Slot& s = in.slots[i];
      Cause& c = targets_[i];
      const bool condition = holds(i, s, c);
      if (!condition && c.idle()) continue;
      auto change = life_.advance(
          c, {s.id, nullptr}, condition, false, in.t, end_reason, [&] { return targetMayRaise(in, i, &targets_); },
          [&](Alarm& a) { fill(a, i, s); });
      if (change) out.push_back(std::move(*change));
    }
    return out;
  }
  // May the target at `slot` raise an alarm of its own now: old enough and
  // measured (EngineOptions::min_target_age_s); with `same_rule`, also no
  // near-duplicate of a target whose alarm of this rule is active
  // (duplicate_radius_m).
  static bool targetMayRaise(const StepInput& in, std::size_t slot, const std::vector<Cause>* same_rule);

  const config::Rule config_;             // the kind's settings
  Lifecycle life_;
  std::vector<Cause> targets_;            // by slot
  std::map<std::string, Cause> named_;    // crowding: its zone; camera_health: by camera id

 private:
  // Restored alarms put back on their causes when this step can judge them;
  // the CLEARED of those that cannot go on.
  std::vector<Alarm> adoptRestored(const StepInput& in);
  std::vector<Alarm> expireRestored(const StepInput& in);
  void seed(Cause& c, Alarm alarm) const;

  DailySchedule schedule_;
  std::map<std::uint64_t, Alarm> restored_targets_;  // target id -> alarm, until its target shows up
  std::map<std::string, Alarm> restored_named_;      // zone or camera id -> alarm
};

// The target's part of an alarm: its id, where it is, the cameras that saw
// it and, in a RAISED (or every message with path_in_updates), its path.
void fillTarget(Alarm& a, const Slot& s, const EngineOptions& options);
// "%.1f", for messages.
std::string oneDecimal(double v);

// Each kind's rule (its file in rules/).
std::unique_ptr<Rule> zoneIntrusionRule(RuleParts parts, Polygon zone);
std::unique_ptr<Rule> loiteringRule(RuleParts parts, Polygon zone);
std::unique_ptr<Rule> speedRule(RuleParts parts);
std::unique_ptr<Rule> tripwireRule(RuleParts parts, Segment wire);
std::unique_ptr<Rule> crowdingRule(RuleParts parts, Polygon zone);
std::unique_ptr<Rule> targetLostRule(RuleParts parts, Polygon zone);
// `site_cameras`: the site's enabled cameras, watched when the rule names none.
std::unique_ptr<Rule> cameraHealthRule(RuleParts parts, std::vector<std::string> site_cameras);

}  // namespace panoptes::alarm
