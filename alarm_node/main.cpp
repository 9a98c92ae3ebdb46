// alarm_node: rules on the 3-D targets, the alarm lifecycle, and sinks to
// the outside world (log, JSON lines, webhook, MQTT, command hook).
#include "node/alarm_node.hpp"

int main(int argc, char** argv) {
  return panoptes::runNode(argc, argv,
                           {.role = "alarm",
                            .summary = "Panoptes alarm node: zone, tripwire, loitering, speed, crowding, "
                                       "lost-target and camera-health rules; alarms to the bus and to sinks.",
                            .needs_camera = false,
                            .needs_config = true,
                            .add_flags = panoptes::alarm_node::addFlags,
                            .make = [](panoptes::NodeContext& ctx) {
                              return std::make_unique<panoptes::alarm_node::AlarmNode>(ctx);
                            }});
}
