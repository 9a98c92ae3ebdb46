// runNode: the steps of a node's life, in order (flags, site, logging,
// participant, the node, status, the stop).
#include <iostream>

#include "node_setup.hpp"
#include "panoptes/common/logging.hpp"
#include "panoptes/common/node.hpp"

namespace panoptes {

int runNode(int argc, char** argv, const NodeSpec& spec) {
  ShutdownSignal& shutdown = ShutdownSignal::install();
  const std::string program = spec.role + "_node";
  Flags flags(program, spec.summary);
  node_setup::addCommonFlags(flags);
  if (spec.add_flags) spec.add_flags(flags);

  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  if (!flags.positional().empty()) {
    std::cerr << program << ": unexpected argument '" << flags.positional().front() << "' (see --help)\n";
    return 2;
  }
  const auto level = node_setup::logLevel(flags, std::cerr);
  if (!level) return 2;
  auto setup = node_setup::loadNodeSite(flags, spec, std::cerr);
  if (!setup) return 2;
  const std::string node_id = setup->node_id;
  logging::init(node_id, *level);
  const auto period = node_setup::statusPeriod(flags, setup->site ? &*setup->site : nullptr, std::cerr);
  if (!period) return 2;

  std::unique_ptr<bus::Participant> participant;
  try {
    bus::ParticipantOptions po = participantOptions(flags, setup->site ? &*setup->site : nullptr, node_id);
    po.name = node_id;
    participant = bus::Participant::open(po);
    spdlog::info("joined DDS domain {} with {}{}{}", po.domain_id, bus::vendorName(po.vendor),
                 po.partition.empty() ? "" : " (partition " + po.partition + ")",
                 po.security.enabled() ? ", DDS-Security as " + node_id : "");
  } catch (const std::invalid_argument& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("cannot join the bus: {}", e.what());
    return 1;
  }

  NodeContext ctx{spec.role, node_id, setup->camera, std::move(setup->site), *participant, shutdown, flags};
  std::unique_ptr<Node> node;
  try {
    node = spec.make(ctx);
  } catch (const std::exception& e) {
    spdlog::error("cannot start: {}", e.what());
    return 2;
  }
  int code = 0;
  {
    StatusReporter status(*participant, node_id, spec.role, *period,
                          [&node](msg::NodeStatus& s) { node->fillStatus(s); });
    try {
      node->start();
      spdlog::info("started");
      shutdown.wait();
      if (shutdown.signalNumber() != 0) spdlog::info("stopping on signal {}", shutdown.signalNumber());
      else spdlog::info("stopping");
    } catch (const std::exception& e) {
      spdlog::error("failed: {}", e.what());
      code = 1;
    }
    node->stop();
  }
  node.reset();
  participant.reset();
  spdlog::info("stopped");
  return code;
}

}  // namespace panoptes
