// fusion_node: 2-D tracks of every calibrated camera in, 3-D targets with
// global identities out.
#include "node/fusion_node.hpp"

int main(int argc, char** argv) {
  return panoptes::runNode(argc, argv,
                           {.role = "fusion",
                            .summary = "Panoptes fusion node: time alignment, cross-camera association, "
                                       "triangulation and 3-D tracking of the cameras' 2-D tracks.",
                            .needs_camera = false,
                            .needs_config = true,
                            .add_flags = panoptes::fusion_node::addFlags,
                            .make = [](panoptes::NodeContext& ctx) {
                              return std::make_unique<panoptes::fusion_node::FusionNode>(ctx);
                            }});
}
