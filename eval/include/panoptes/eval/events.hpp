#pragma once
// Alarms scored against the events a correct system must report: the one
// event matching of the project, used by bench_alarm_eval, the demo's report
// and the end-to-end tests. No DDS, no clock.
//
// An expected event is answered by one alarm of its rule that reports that
// kind of event (a RAISED zone intrusion reports a zone entry, its CLEARED the
// exit; tripwire, loitering, running and camera health are RAISED alarms),
// with the same direction (tripwires) and camera (camera health), within
// [event - early_s, event + late_s]. Among several candidates: when both the
// event and the alarm name a walker (a bench that maps target ids to walkers)
// only that walker's alarms qualify and the earliest wins; otherwise the
// alarm nearest the event's place wins. An alarm answers one event. Events
// are taken in time order.
//
// An alarm that answers no event is a duplicate when every walker it may be
// about (the one it names, or those within same_walker_m of its place) had
// its event of that rule and kind answered before, else a false alarm.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "panoptes/alarm.pb.h"
#include "panoptes/sim/world.hpp"

namespace panoptes::eval {

struct ExpectedAlarm {
  double time_s = 0;          // scenario seconds, when the condition starts
  std::string rule_id;        // the site rule that must fire
  std::string kind;           // zone_enter, zone_exit, tripwire, loitering, running, camera_health
  std::uint32_t walker_id = 0;  // 0: not about a walker (camera health)
  std::string camera;         // camera health: the camera
  std::string direction;      // tripwire: "a_to_b" / "b_to_a"
  double x = 0, y = 0;        // where (walker events), metres
  bool has_place = false;
};

struct ReportedAlarm {
  double time_s = 0;          // scenario seconds
  std::string rule_id;
  std::string kind;           // the event kind it reports (eventKindOf), "" for none
  std::uint32_t walker_id = 0;  // 0: not known
  std::string camera;
  std::string direction;
  double x = 0, y = 0;
  std::string alarm_id;
};

// The kind of event an alarm of `rule_kind` in `state` reports, "" for an
// alarm that reports none (an UPDATED one, the CLEARED of a tripwire, ...).
std::string eventKindOf(const std::string& rule_kind, msg::AlarmState state);
// A recorded alarm; `start_ns` is the capture time of scenario frame 0.
ReportedAlarm reportedAlarm(const msg::Alarm& alarm, std::int64_t start_ns);
// The world's expected events that name a rule (zone exits only when asked:
// they end an alarm rather than raise one).
std::vector<ExpectedAlarm> expectedAlarms(const sim::World& world, bool with_zone_exits);

struct EventOptions {
  double early_s = 1.0;  // an alarm may come this much before its event (debounce is measured from detection)
  double late_s = 3.0;   // and this much after it (debounce, confirmation and fusion lag)
  // Events counted: time in [from_s, until_s - late_s] (a run that ends
  // before an event's alarm could come does not miss it). Events outside
  // still take their alarm, so that it is not counted as a false one; and
  // only alarms in [from_s, until_s - late_s] are counted as duplicates or
  // false alarms.
  double from_s = 0;
  double until_s = std::numeric_limits<double>::infinity();
  double same_walker_m = 1.0;  // metres: walkers an alarm without a walker id may be about
};

struct EventResult {
  ExpectedAlarm event;
  int index = -1;      // index of the event in the events given
  int alarm = -1;      // index into the alarms given, -1: missed
  double delay_s = 0;  // alarm time minus event time
};

struct EventReport {
  std::vector<EventResult> expected;  // the counted events
  std::vector<int> duplicates;        // alarms that answered no event and repeat one that was answered
  std::vector<int> false_alarms;      // alarms that answered no event otherwise (counted window only)
  int matched = 0;
  int missed = 0;
};

// `alarms` may hold alarms of any kind; those reporting no event are ignored.
EventReport matchEvents(const std::vector<ExpectedAlarm>& events, const std::vector<ReportedAlarm>& alarms,
                        const sim::World* world, const EventOptions& options = {});

}  // namespace panoptes::eval
