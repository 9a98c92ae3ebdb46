#pragma once
// One rule for stamps ahead of the receiving host's clock, for every node
// that keeps "latest" or step-clock state from the times its input carries
// (docs/security.md, "What the nodes refuse").

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "panoptes/common/time.hpp"

namespace panoptes {

// A genuine stamp is a capture time: by the time a message derived from it
// reaches another node it is in the past on that node's clock, unless the
// hosts' clocks disagree. So a stamp may be ahead of the receiver's clock by
// the hosts' disagreement at most: the site's `max_clock_ahead_s`, 0.5 s by
// default (NTP or chrony keep hosts of one network within milliseconds; a
// host off by more than half a second has a broken time service, which the
// refusals then show). Anything further ahead would move a step clock or a
// "latest" time into the future, where it would shut out the genuine,
// older messages: it is refused, counted with its reason, and changes no
// state.
inline constexpr double kDefaultMaxClockAheadS = 0.5;

// Why `time_ns` cannot be taken at `now_ns` (the receiving host's wall
// clock) with at most `max_ahead_s` of skew: "capture time 1.900 s ahead of
// this host's clock (at most 0.5 s)", `what` naming the stamp; empty when it
// can. No clock read: cores call it with the time they are given.
inline std::string aheadOf(Nanos time_ns, Nanos now_ns, double max_ahead_s, std::string_view what) {
  if (time_ns <= now_ns + fromSeconds(max_ahead_s)) return {};
  char buf[96];
  std::snprintf(buf, sizeof buf, " %.3f s ahead of this host's clock (at most %g s)", toSeconds(time_ns - now_ns),
                max_ahead_s);
  return std::string(what) + buf;
}

// The same against this host's wall clock now (node adapters).
std::string aheadOfClock(std::int64_t time_ns, double max_ahead_s, std::string_view what);

}  // namespace panoptes
