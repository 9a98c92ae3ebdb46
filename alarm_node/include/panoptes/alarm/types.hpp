#pragma once
// What the alarm core takes and gives: targets of a fusion step in, alarm
// state changes out. Its own types, not the bus messages: the node adapter
// converts (alarm_node/node/messages.hpp).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace panoptes::alarm {

struct Vec3 {
  double x = 0;
  double y = 0;
  double z = 0;
};

enum class TargetState { Tentative, Confirmed, Coasting, Deleted };

// One target of a fusion step.
struct Target {
  std::uint64_t id = 0;                // global id
  Vec3 position;                       // metres, foot point
  Vec3 velocity;                       // metres per second
  std::vector<std::string> cameras;    // cameras that saw it in this step
  TargetState state = TargetState::Confirmed;
  std::int64_t first_seen_ns = 0;      // when fusion created it (0: unknown, first step seen)
};
// Every live target of one fusion step.
using Targets = std::vector<Target>;

// When a camera was last seen (frames or status), on the same clock as the
// step time.
struct CameraSeen {
  std::string camera_id;
  std::int64_t last_seen_ns = 0;
};

struct StepContext {
  int utc_offset_s = 0;              // local time = UTC + this (schedules)
  std::vector<CameraSeen> cameras;   // for camera_health rules
};

enum class AlarmState { Raised, Updated, Cleared };
enum class Severity { Info, Warning, Critical };

// "RAISED", "UPDATED", "CLEARED" (as panoptes.msg.AlarmState names them).
inline const char* stateName(AlarmState s) {
  switch (s) {
    case AlarmState::Raised: return "RAISED";
    case AlarmState::Updated: return "UPDATED";
    case AlarmState::Cleared: return "CLEARED";
  }
  return "";
}

struct Evidence {
  std::vector<std::string> cameras;  // cameras that saw the target(s); camera_health: the camera
  double value = 0;                  // the measured quantity (speed m/s, dwell s, count, silence s)
  double threshold = 0;              // the rule's threshold for `value`
  std::string direction;             // tripwire crossing: "a_to_b" or "b_to_a"
  std::vector<Vec3> path;            // recent positions of the target, metres (EngineOptions)
};

// One state change of an alarm (engine.hpp: ids, lifecycle, each rule's
// evidence). The node sends it as a panoptes.msg.Alarm, with its snapshot.
struct Alarm {
  std::string alarm_id;                // "<rule_id>/<cause>/<raised_time_ns>"
  std::string rule_id;
  std::string rule_kind;               // "zone_intrusion", "tripwire", ... (config::RuleKind)
  AlarmState state = AlarmState::Raised;
  Severity severity = Severity::Warning;
  std::vector<std::uint64_t> target_ids;
  std::optional<Vec3> where;           // metres; none for camera_health
  std::string zone_id;                 // zone or tripwire id, if any
  std::int64_t raised_time_ns = 0;     // step clock
  std::int64_t time_ns = 0;            // time of this state change
  std::string message;                 // one line for a human
  Evidence evidence;
  std::uint32_t update_count = 0;      // UPDATED messages so far
};

}  // namespace panoptes::alarm
