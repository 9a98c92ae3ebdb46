#pragma once
// Internal: the two vendor backends behind Participant::open.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "panoptes/bus/bus.hpp"

namespace panoptes::bus::detail {

extern const char* const kFastDdsLoopbackXml;
extern const char* const kCycloneDdsLoopbackXml;

// The XML text of the vendor profile to use: the file given, the
// environment's, or the built-in loopback one. `origin` says which, for
// messages. Throws std::runtime_error when a named file cannot be read.
std::string profileXml(const ParticipantOptions& options, std::string* origin);

// "'a', 'b'" or "the default partition", for messages.
std::string describePartitions(const std::vector<std::string>& partitions);

// A remote or local endpoint seen by discovery, by endpoint GUID.
struct DiscoveredEndpoint {
  std::string topic, type;
  bool writer = false;
};
// Endpoints summed up per topic (both backends list topics this way).
std::vector<DiscoveredTopic> summarizeEndpoints(const std::map<std::string, DiscoveredEndpoint>& endpoints);

// Failed writes, logged at most once a second per writer with the count of
// those not logged (a dead link fails every write; a line each would flood
// the log and slow the writer down). Call under the writer's lock.
class WriteFailureLog {
 public:
  // True when this failure is to be logged; `suppressed` is how many were not since.
  bool shouldLog(std::uint64_t* suppressed);

 private:
  std::int64_t last_ns_ = 0;
  std::uint64_t suppressed_ = 0;
};

std::unique_ptr<Participant> openFastDds(const ParticipantOptions& options);
std::unique_ptr<Participant> openCycloneDds(const ParticipantOptions& options);

}  // namespace panoptes::bus::detail
