#pragma once
// Daily activity windows of a rule (config::Schedule), in local civil time.
// No clock is read: the caller gives the time and its offset from UTC.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "panoptes/config/rules.pb.h"

namespace panoptes::alarm {

// Local civil time broken down as the schedule needs it.
struct LocalTime {
  int weekday = 0;         // 0 = Sunday .. 6
  int minute_of_day = 0;   // 0 .. 1439
};

// `time_ns` (ns since the Unix epoch, UTC) shifted by `utc_offset_s`
// (seconds east of UTC, e.g. 3600 for CET) into a local weekday and minute.
LocalTime localTime(std::int64_t time_ns, int utc_offset_s);

// One window: [start, end) minutes of the day; end <= start crosses
// midnight (end == start: the whole day). `weekdays` are the days a window
// starts on (empty: every day); the part after midnight of a crossing
// window belongs to the day it started.
struct DailyWindow {
  int start_minute = 0;
  int end_minute = 0;
  std::vector<int> weekdays;
  bool contains(LocalTime t) const;
};

class DailySchedule {
 public:
  // Parses "HH:MM" fields and weekdays; an error message on a bad value.
  static std::optional<DailySchedule> parse(
      const google::protobuf::RepeatedPtrField<config::Schedule>& windows, std::string* error);
  // No windows: always active.
  bool active(LocalTime t) const;
  bool alwaysActive() const { return windows_.empty(); }

 private:
  std::vector<DailyWindow> windows_;
};

}  // namespace panoptes::alarm
