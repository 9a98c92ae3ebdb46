#pragma once
// The alarm core: rules from the site config evaluated on 3-D targets, and
// the alarm lifecycle (raised, updated, cleared). No DDS, no logging, no
// clock: the node passes the targets, the time and the local-time offset.
//
//   auto made = alarm::Engine::create(site);
//   if (!made.ok()) ... made.error().str() ...;
//   alarm::Engine& engine = *made;
//   for each fusion step:  for (alarm::Alarm& a : engine.step(targets, t_ns, ctx)) ...;
//
// Rule semantics (world metres, seconds; rules.proto holds the settings):
//  zone_intrusion  a target is in the zone. It enters when its position is
//                  inside the polygon and leaves when it is more than
//                  `hysteresis` metres outside it. RAISED after `debounce_s`
//                  inside, CLEARED when it leaves.
//  tripwire        a target's step from its previous to its current position
//                  crosses the segment a-b. A_TO_B is a crossing from the left
//                  of a->b to its right (looking from a towards b, x east,
//                  y north: for a=(0,0), b=(0,1) a target moving from x<0 to
//                  x>0 crosses A_TO_B). The crossing is confirmed when the
//                  target is still on the new side `debounce_s` later and at
//                  least hysteresis/2 beyond the line; going back more than
//                  hysteresis/2 before that cancels it. A crossing is a
//                  momentary alarm: RAISED and CLEARED in the same step.
//  loitering       a target is in the zone (membership as above) longer than
//                  `dwell_s`; value = dwell seconds.
//  speed           ground speed above `speed_mps`; it ends below
//                  speed_mps - hysteresis.
//  crowding        more than `max_count` targets in the zone; it ends at or
//                  below max_count * (1 - hysteresis).
//  target_lost     a target that was in the zone for at least `debounce_s`
//                  is deleted (state DELETED) or vanishes (absent from the
//                  input for longer than EngineOptions::absent_grace_s);
//                  momentary, like tripwire.
//  camera_health   a camera (rule.camera, or every camera of the site when
//                  empty; StepContext::cameras of others are ignored) not seen
//                  for `timeout_s` or longer; a camera never seen counts from
//                  the first step. CLEARED when it is seen again. (No
//                  hysteresis: the debounce is what steadies it.)
// Every rule: the condition must hold `debounce_s` before RAISED; after a
// CLEARED the same cause (rule + target, zone or camera) raises nothing for
// `cooldown_s` (if the condition still holds then, it raises); outside its
// schedule a rule raises nothing and its active alarms are CLEARED.
// While active, an alarm is UPDATED at most every update_period_s, and at
// once when the set of targets involved changes (crowding).
// Alarm ids are "<rule_id>/<cause>/<raised_time_ns>" (cause: "t<target id>",
// the zone id, or the camera id): stable for the alarm's life and unique.
// Tentative targets are ignored (treated as absent). Young and coasting
// targets, and near-duplicates of an alarmed target, wait (EngineOptions).
//
// Restart (restore(), before the first step): the alarms the node had
// announced as active before it stopped or was killed (their latest
// message, from its state file) are reconciled with what the first steps
// show. Each is pending until its rule can judge it, then either goes on
// (the same alarm id, raise time and update count: no new RAISED; its next
// message is UPDATED, update_count + 1) or is CLEARED ("ended (<reason>)"):
//  zone_intrusion, loitering, speed: at the first step with targets
//      (step(), not tick(): a tick knows no targets) in which the target is
//      present, the alarm is put back on its target as if it had been
//      active all along (the zone's hysteresis applies: the target counts
//      as inside since the alarm's condition began; speed's lower threshold
//      applies), then the rule's step decides: still true, it goes on; not
//      true, CLEARED with the rule's own reason ("left the zone", "slowed
//      down"). A target not present (or only tentative) in any step within
//      EngineOptions::restore_grace_s of the first step with targets:
//      CLEARED, "target gone while the alarm node was down".
//  crowding: put back at the first step with targets, then judged by the
//      step (its hysteresis applies; the zone's members are counted anew).
//  camera_health: put back at the first step or tick; the camera counts as
//      silent since its alarm's silence began (time of the last message
//      less the silence it reported) until it is seen again, which clears
//      it. So a camera still dead goes on, one that came back is CLEARED
//      once its first status since the restart arrives.
//  a rule now outside its schedule: CLEARED, "outside schedule".
//  a rule no longer in the site (or of another kind), an id that does not
//      name a cause of the rule, a momentary kind (tripwire, target_lost):
//      CLEARED at the first step or tick.
// Cooldowns and debounces in progress are not kept across a restart.

#include <cstdint>
#include <memory>
#include <vector>

#include "panoptes/alarm/types.hpp"
#include "panoptes/common/expected.hpp"
#include "panoptes/config/site.pb.h"

namespace panoptes::alarm {

struct EngineOptions {
  double update_period_s = 1.0;   // UPDATED at most this often per alarm
  double absent_grace_s = 0.5;    // a target missing this long is gone
  double path_spacing_s = 0.5;    // evidence.path: one position per this
  int path_length = 8;            // evidence.path: at most this many points
  // evidence.path is sent with RAISED; UPDATED messages (and so CLEARED
  // after an update) carry only `where`, unless this is set. The path is
  // most of an alarm message's cost (bench_alarm_speed --path).
  bool path_in_updates = false;
  // Restart (restore()): an alarm of a target that is in no step for this
  // long after the first step with targets is CLEARED (its target is gone).
  // Fusion sends every live target in every step, so a target still there
  // shows up in the first one; the grace covers a step or two lost.
  double restore_grace_s = 1.0;
  // Robustness to a real tracker's output (bench_alarm_eval, tracker input):
  // a target raises an alarm of its own (zone, loitering, speed, tripwire)
  // only when it is at least `min_target_age_s` old (Target::first_seen_ns,
  // else its first step here) and measured in this step (CONFIRMED, not
  // COASTING: a coasting target's position and speed are predictions). Until
  // then its condition may hold and its debounce runs, so it raises at the
  // first step it qualifies (a tripwire crossing stays pending). 0: off.
  // alarm_node uses kTrackedInput's values.
  double min_target_age_s = 0;
  // A target that appeared within this many metres of another one (a split:
  // fusion gave one person a second global id) raises no zone, loitering or
  // speed alarm while it is this close to a target whose alarm of the same
  // rule is active: the person raises once. People who came in apart and
  // walk together raise one alarm each. 0: off.
  double duplicate_radius_m = 0;
};
// The settings for fusion output (alarm_node, bench_alarm_eval): 1.5 s is
// longer than the ghost targets fusion makes of a tracker's short-lived
// false tracks lived in the standard scenario, and shorter than any walker
// takes from appearing at the edge of the area to a zone; 1 m is about two
// people side by side.
inline constexpr EngineOptions kTrackedInput{.min_target_age_s = 1.5, .duplicate_radius_m = 0.5};

// Not thread-safe: one thread calls step() (the node's subscriber callback
// or its own loop); activeAlarms() from the same thread.
class Engine {
 public:
  // Zones, tripwires, rules and camera ids from the site. The site is
  // checked by config::checkAlarmRules (what loadSite runs too): a bad one
  // is refused with the first problem's field, every problem in the
  // message. Bad options are refused with field "options".
  static Expected<Engine> create(const config::Site& site, EngineOptions options = {});
  Engine(Engine&&) noexcept;
  Engine& operator=(Engine&&) noexcept;
  ~Engine();

  // One evaluation at `time_ns` (capture-time clock, ns since epoch; must
  // not go backwards). Returns the state changes of this step in order.
  // `targets` is every live target of the step; a target missing from it
  // for longer than absent_grace_s is gone.
  std::vector<Alarm> step(const Targets& targets, std::int64_t time_ns, const StepContext& context = {});
  // The same without new targets: camera_health and schedules are
  // evaluated, every target keeps its last state (none counts as absent).
  // For when no Targets3D arrives (fusion silent): call it about once a
  // second so a camera that stops is still reported.
  std::vector<Alarm> tick(std::int64_t time_ns, const StepContext& context = {});

  // Restart: the alarms announced as active before (state Raised or
  // Updated), reconciled by the first steps (above). Call before the first
  // step. Returns a line for each alarm that cannot go on whatever the
  // steps show (its rule is gone, ...): those are CLEARED at the first step
  // or tick.
  std::vector<std::string> restore(std::vector<Alarm> active);

  // The latest message of every active alarm (restored ones not yet judged
  // included).
  std::vector<Alarm> activeAlarms() const;
  std::size_t ruleCount() const;
  // Camera reports (StepContext::cameras) ignored because the site does
  // not name that camera (a site that names no camera knows none: an
  // invented id never raises an alarm).
  std::uint64_t foreignCameras() const;

 private:
  struct Impl;
  explicit Engine(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace panoptes::alarm
