// tracker_node: one per camera. Subscribes to its camera's frames, runs the
// 2-D tracker core, publishes Tracks2D per processed frame.
#include "node/tracker_node.hpp"

int main(int argc, char** argv) {
  return panoptes::runNode(argc, argv,
                           {.role = "tracker",
                            .summary = "Panoptes tracker node: background subtraction, blob filtering, template "
                                       "matching with update and colour tracking on one camera's frames.",
                            .needs_camera = true,
                            .needs_config = true,
                            .add_flags = panoptes::tracker_node::addFlags,
                            .make = [](panoptes::NodeContext& ctx) {
                              return std::make_unique<panoptes::tracker_node::TrackerNode>(ctx);
                            }});
}
