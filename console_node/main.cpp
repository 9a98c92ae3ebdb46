// console_node: the operator's console (docs/console.md). Listens to the
// whole bus, serves the live map, the camera grid, the alarms and the nodes
// over HTTP(S), writes operators' acknowledgements back on the bus, and
// serves /metrics for Prometheus.
#include "node/console_node.hpp"

int main(int argc, char** argv) {
  return panoptes::runNode(argc, argv,
                           {.role = "console",
                            .summary = "Panoptes console node: the operator's live map, camera grid, alarms and "
                                       "nodes in a browser, and /metrics for Prometheus.",
                            .needs_camera = false,
                            .needs_config = true,
                            .add_flags = panoptes::console_node::addFlags,
                            .make = [](panoptes::NodeContext& ctx) {
                              return std::make_unique<panoptes::console_node::ConsoleNode>(ctx);
                            }});
}
