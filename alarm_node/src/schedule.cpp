#include "panoptes/alarm/schedule.hpp"

#include <algorithm>
#include <charconv>

namespace panoptes::alarm {
namespace {


// "HH:MM" (two digits each, as checkAlarmRules wants) -> minutes since
// midnight, 0..1439; nullopt when malformed.
std::optional<int> parseHhMm(const std::string& s) {
  const auto colon = s.find(':');
  if (colon != 2 || s.size() != 5) return std::nullopt;
  int h = -1;
  int m = -1;
  const char* begin = s.data();
  auto [ph, eh] = std::from_chars(begin, begin + colon, h);
  auto [pm, em] = std::from_chars(begin + colon + 1, begin + s.size(), m);
  if (eh != std::errc{} || em != std::errc{} || ph != begin + colon || pm != begin + s.size()) {
    return std::nullopt;
  }
  if (h < 0 || h > 23 || m < 0 || m > 59) return std::nullopt;
  return h * 60 + m;
}

bool onDay(const std::vector<int>& days, int weekday) {
  return days.empty() || std::find(days.begin(), days.end(), weekday) != days.end();
}

}  // namespace

LocalTime localTime(std::int64_t time_ns, int utc_offset_s) {
  // Floor division so that times before the epoch still map correctly.
  std::int64_t s = time_ns / 1'000'000'000;
  if (time_ns % 1'000'000'000 < 0) --s;
  s += utc_offset_s;
  std::int64_t days = s / 86400;
  std::int64_t rem = s % 86400;
  if (rem < 0) {
    rem += 86400;
    --days;
  }
  // 1970-01-01 was a Thursday (4).
  int weekday = static_cast<int>((days + 4) % 7);
  if (weekday < 0) weekday += 7;
  return {weekday, static_cast<int>(rem / 60)};
}

bool DailyWindow::contains(LocalTime t) const {
  if (start_minute == end_minute) return onDay(weekdays, t.weekday);
  if (start_minute < end_minute) {
    return onDay(weekdays, t.weekday) && t.minute_of_day >= start_minute &&
           t.minute_of_day < end_minute;
  }
  // Crosses midnight: the evening part on its day, the morning part on the next.
  if (t.minute_of_day >= start_minute) return onDay(weekdays, t.weekday);
  if (t.minute_of_day < end_minute) return onDay(weekdays, (t.weekday + 6) % 7);
  return false;
}

std::optional<DailySchedule> DailySchedule::parse(
    const google::protobuf::RepeatedPtrField<config::Schedule>& windows, std::string* error) {
  DailySchedule out;
  for (int i = 0; i < windows.size(); ++i) {
    const config::Schedule& w = windows.Get(i);
    const auto start = parseHhMm(w.start());
    const auto end = parseHhMm(w.end());
    if (!start || !end) {
      *error = "schedule[" + std::to_string(i) + "]: start and end must be \"HH:MM\" (got \"" +
               w.start() + "\", \"" + w.end() + "\")";
      return std::nullopt;
    }
    DailyWindow window{*start, *end, {}};
    for (const std::uint32_t d : w.weekdays()) {
      if (d > 6) {
        *error = "schedule[" + std::to_string(i) + "]: weekday " + std::to_string(d) +
                 " out of range 0 (Sunday) .. 6";
        return std::nullopt;
      }
      window.weekdays.push_back(static_cast<int>(d));
    }
    out.windows_.push_back(std::move(window));
  }
  return out;
}

bool DailySchedule::active(LocalTime t) const {
  if (windows_.empty()) return true;
  return std::any_of(windows_.begin(), windows_.end(),
                     [&](const DailyWindow& w) { return w.contains(t); });
}

}  // namespace panoptes::alarm
