// fusion_node: joins the bus and reports its status; its pipeline comes with
// its core (see docs/architecture.md).
#include "panoptes/common/node.hpp"

namespace {

class FusionNode final : public panoptes::Node {
 public:
  void start() override {}
  void stop() override {}
  void fillStatus(panoptes::msg::NodeStatus& status) override {
    status.set_state(panoptes::msg::RUNNING);
    status.set_detail("waiting for its core: status only");
  }
};

}  // namespace

int main(int argc, char** argv) {
  return panoptes::runNode(argc, argv,
                           {.role = "fusion",
                            .summary = "Panoptes fusion node.",
                            .needs_camera = false,
                            .needs_config = false,
                            .add_flags = {},
                            .make = [](panoptes::NodeContext&) { return std::make_unique<FusionNode>(); }});
}
