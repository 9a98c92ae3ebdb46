#pragma once
// The node adapter's conversions between the bus messages and the alarm
// core's own types (panoptes/alarm/types.hpp). No DDS.

#include <vector>

#include "panoptes/alarm.pb.h"
#include "panoptes/alarm/types.hpp"
#include "panoptes/targets3d.pb.h"

namespace panoptes::alarm_node {

// The targets of a Targets3D (global id, position, velocity, cameras,
// state, first seen).
alarm::Targets targetsFrom(const msg::Targets3D& message);

// The bus message of an alarm state change (no snapshot: the output thread
// attaches it).
msg::Alarm toMessage(const alarm::Alarm& alarm);
std::vector<msg::Alarm> toMessages(const std::vector<alarm::Alarm>& alarms);
// Back: the core's alarm of a message (the node's state file, for
// Engine::restore). Snapshot and idempotency key are not the core's.
alarm::Alarm fromMessage(const msg::Alarm& message);

}  // namespace panoptes::alarm_node
