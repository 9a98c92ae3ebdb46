#pragma once
// /metrics: the site's figures in Prometheus text format 0.0.4, by
// Prometheus conventions (base units: seconds, bytes, ratios; counters end
// in _total; labels camera, node, rule, severity, sink). docs/console.md
// lists every family.

#include <cstdint>
#include <map>
#include <string>

#include "panoptes/common/time.hpp"
#include "panoptes/console/site_state.hpp"

namespace panoptes::console {

// The console's own counters (kept by the node adapter).
struct ConsoleCounters {
  std::map<std::string, std::uint64_t> jpegs_sent;   // per camera
  std::uint64_t event_streams = 0;                   // open now
  std::uint64_t logins_ok = 0, logins_failed = 0;
  std::uint64_t requests_refused = 0;                // 401/403 answers
  std::uint64_t frames_received = 0;                 // frames the console itself received
};

std::string renderMetrics(const SiteState& state, const ConsoleCounters& console, Nanos now);

// A label value escaped for the text format (\\, \", \n).
std::string escapeLabel(const std::string& value);

}  // namespace panoptes::console
