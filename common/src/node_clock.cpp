#include "panoptes/common/clock_ahead.hpp"

#include "panoptes/common/time.hpp"

namespace panoptes {

std::string aheadOfClock(std::int64_t time_ns, std::string_view what) {
  const Nanos now = wallNs();
  if (time_ns <= now + fromSeconds(kMaxClockAheadS)) return {};
  return std::string(what) + " " + std::to_string(toSeconds(time_ns - now)) + " s ahead of this host's clock";
}

}  // namespace panoptes
