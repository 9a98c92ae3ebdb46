#include "panoptes/bus/topics.hpp"

#include <array>

namespace panoptes::bus {

namespace {

// The QoS table of docs/architecture.md. Writers are KEEP_LAST everywhere: Fast DDS
// 2.9.1 stops delivering on keyed topics with a KEEP_ALL writer once
// max_samples_per_instance is reached (docs/dds.md).
constexpr std::array<TopicSpec, 6> kTopics = {{
    // Frames: newest wins; a late frame is worth nothing.
    {Topic::Frames, "panoptes/frames", "panoptes.msg.Frame", true, Reliability::BestEffort,
     Durability::Volatile, 2, 0.0, 0.0},
    // Per-camera tracks: fusion must see each one; a short backlog per camera.
    {Topic::Tracks2D, "panoptes/tracks2d", "panoptes.msg.Tracks2D", true, Reliability::Reliable,
     Durability::Volatile, 8, 0.0, 0.1},
    {Topic::Targets3D, "panoptes/targets3d", "panoptes.msg.Targets3D", false, Reliability::Reliable,
     Durability::Volatile, 8, 0.0, 0.1},
    // Alarms: the latest state of every alarm is kept for late joiners.
    {Topic::Alarms, "panoptes/alarms", "panoptes.msg.Alarm", true, Reliability::Reliable,
     Durability::TransientLocal, 1, 0.0, 0.1},
    // Status: latest per node; liveliness tells when a node is gone.
    {Topic::Status, "panoptes/status", "panoptes.msg.NodeStatus", true, Reliability::Reliable,
     Durability::Volatile, 1, 5.0, 0.05},
    // Operators' acknowledgements and comments (console_node): one instance
    // per note, all kept by their writer for a console or recorder that
    // joins later.
    {Topic::AlarmAcks, "panoptes/alarm_acks", "panoptes.msg.AlarmAck", true, Reliability::Reliable,
     Durability::TransientLocal, 1, 0.0, 0.1},
}};

}  // namespace

const TopicSpec& spec(Topic t) { return kTopics[static_cast<std::size_t>(t)]; }

std::span<const TopicSpec> allTopics() { return kTopics; }

std::optional<Topic> topicByName(std::string_view name) {
  for (const auto& s : kTopics) {
    if (s.name == name) return s.topic;
    if (s.name.substr(s.name.find('/') + 1) == name) return s.topic;
  }
  return std::nullopt;
}

}  // namespace panoptes::bus
