#pragma once
// What every node executable shares: the common flags, logging, the
// participant, status at 1 Hz, and a clean stop on SIGINT/SIGTERM.
//
//   int main(int argc, char** argv) {
//     return panoptes::runNode(argc, argv, {
//         .role = "tracker", .summary = "...", .needs_camera = true,
//         .make = [](panoptes::NodeContext& ctx) { return std::make_unique<TrackerNode>(ctx); }});
//   }
//
// The parts, each in its own header (included here, so a node includes
// this one): shutdown.hpp (SIGINT/SIGTERM), node_status.hpp (NodeStatus and
// topic counters), dds_options.hpp (the DDS flags and participant options),
// clock_ahead.hpp (stamps ahead of this host's clock).

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "panoptes/bus/bus.hpp"
#include "panoptes/common/clock_ahead.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/dds_options.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/node_status.hpp"
#include "panoptes/common/shutdown.hpp"
#include "panoptes/status.pb.h"

namespace panoptes {

// What a node is given when it is built.
struct NodeContext {
  std::string role;
  std::string node_id;
  std::string camera_id;                   // --camera, for camera and tracker nodes
  std::optional<config::LoadedSite> site;  // --config
  bus::Participant& participant;
  ShutdownSignal& shutdown;
  const Flags& flags;                      // for node-specific options
};

// A node: starts its threads, stops them, reports its status.
class Node {
 public:
  virtual ~Node() = default;
  virtual void start() = 0;
  // Returns when the node's threads have ended.
  virtual void stop() = 0;
  // Called on the status thread: the node's state, detail, counters.
  virtual void fillStatus(msg::NodeStatus& status) = 0;
};

struct NodeSpec {
  std::string role;        // "camera", "tracker", "fusion", "alarm"
  std::string summary;     // one line for --help
  bool needs_camera = false;   // --camera is required
  bool needs_config = false;   // --config is required
  std::function<void(Flags&)> add_flags;   // node-specific options
  std::function<std::unique_ptr<Node>(NodeContext&)> make;
};

// Parses the common flags (--config, --camera, --node-id, --dds, --domain,
// --dds-profile, --partition, --log-level, --status-period), sets up
// logging, opens the participant, builds and starts the node, publishes
// status, and on SIGINT/SIGTERM stops everything. Returns the exit code:
// 0 on a clean stop, 2 on bad flags or config, 1 on a failure at run time.
int runNode(int argc, char** argv, const NodeSpec& spec);

}  // namespace panoptes
