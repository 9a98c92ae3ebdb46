#pragma once
// One rule for stamps ahead of this host's clock, for every node that steps
// on the times its input carries.

#include <cstdint>
#include <string>
#include <string_view>

namespace panoptes {

// Hosts' clocks may disagree by this much. A message stamped further ahead
// of this host's clock would move a step clock into the future; nodes refuse
// it and count it as malformed.
inline constexpr double kMaxClockAheadS = 2.0;
// Why `time_ns` cannot be taken ("capture time 3600.0 s ahead of this
// host's clock"; `what` names the stamp), or empty when it can.
std::string aheadOfClock(std::int64_t time_ns, std::string_view what);

}  // namespace panoptes
