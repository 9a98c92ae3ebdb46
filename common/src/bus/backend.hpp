#pragma once
// Internal: the two vendor backends behind Participant::open.
#include <memory>
#include <string>

#include "panoptes/bus/bus.hpp"

namespace panoptes::bus::detail {

extern const char* const kFastDdsLoopbackXml;
extern const char* const kCycloneDdsLoopbackXml;

// The XML text of the vendor profile to use: the file given, the
// environment's, or the built-in loopback one. `origin` says which, for
// messages. Throws std::runtime_error when a named file cannot be read.
std::string profileXml(const ParticipantOptions& options, std::string* origin);

std::unique_ptr<Participant> openFastDds(const ParticipantOptions& options);
std::unique_ptr<Participant> openCycloneDds(const ParticipantOptions& options);

}  // namespace panoptes::bus::detail
