#include "panoptes/common/clock_ahead.hpp"

namespace panoptes {

std::string aheadOfClock(std::int64_t time_ns, double max_ahead_s, std::string_view what) {
  return aheadOf(time_ns, wallNs(), max_ahead_s, what);
}

}  // namespace panoptes
