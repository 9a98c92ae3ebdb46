// camera_node: one process per camera. Reads its source (video file, image
// folder, device or URL, or the synthetic scene) and publishes Frames.
#include "node/camera_node.hpp"

int main(int argc, char** argv) {
  return panoptes::runNode(argc, argv,
                           {.role = "camera",
                            .summary = "Panoptes camera node: publishes one camera's frames on panoptes/frames.",
                            .needs_camera = true,
                            .needs_config = true,
                            .add_flags = panoptes::camera_node::addFlags,
                            .make = [](panoptes::NodeContext& ctx) {
                              return std::make_unique<panoptes::camera_node::CameraNode>(ctx);
                            }});
}
