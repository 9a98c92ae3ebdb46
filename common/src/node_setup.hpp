#pragma once
// runNode's steps before it joins the bus, private to panoptes_node: the
// common flags (node_options.cpp) and the node's site, camera and id
// (node_site.cpp). Each writes "PROGRAM: why" to `err` and returns nullopt
// on a bad value; runNode then exits 2.

#include <optional>
#include <ostream>
#include <string>

#include <spdlog/spdlog.h>

#include "panoptes/common/config.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/node.hpp"

namespace panoptes::node_setup {

// The flags every node takes: --config, --camera, --node-id, --log-level,
// --status-period and the DDS flags.
void addCommonFlags(Flags& flags);

// --log-level.
std::optional<spdlog::level::level_enum> logLevel(const Flags& flags, std::ostream& err);

// --status-period, else the site's status_period_s, else 1 s.
std::optional<double> statusPeriod(const Flags& flags, const config::LoadedSite* site, std::ostream& err);

// --config loaded and checked, --camera checked against it and the spec,
// and the node id (--node-id, else ROLE or ROLE-CAMERA).
struct NodeSite {
  std::optional<config::LoadedSite> site;
  std::string camera;
  std::string node_id;
};
std::optional<NodeSite> loadNodeSite(const Flags& flags, const NodeSpec& spec, std::ostream& err);

}  // namespace panoptes::node_setup
