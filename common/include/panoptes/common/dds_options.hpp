#pragma once
// The DDS flags (--dds, --domain, --dds-profile, --partition) and the
// participant options they give, shared by the nodes and the tools.

#include "panoptes/bus/bus.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/flags.hpp"

namespace panoptes {

// Adds the DDS flags to a Flags.
void addDdsFlags(Flags& flags);
// The participant options from the flags, the environment (PANOPTES_DDS,
// PANOPTES_DOMAIN, PANOPTES_PARTITION) and the site's dds section, in that
// order of precedence. On a secured site (dds.security_dir) the DDS-Security
// files of `identity` (a node id; the tools: "operator"). Throws
// std::invalid_argument naming a bad value, a missing security file, or
// another vendor than a secured site's.
bus::ParticipantOptions participantOptions(const Flags& flags, const config::LoadedSite* site,
                                           const std::string& identity = "operator");

}  // namespace panoptes
