#pragma once
// The topics of Panoptes and their QoS: one table, in code (docs/architecture.md, Data
// flow). Backends translate a TopicSpec into vendor QoS; nothing else does.

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace panoptes::bus {

enum class Topic : std::uint8_t { Frames, Tracks2D, Targets3D, Alarms, Status, AlarmAcks };

enum class Reliability : std::uint8_t { BestEffort, Reliable };
enum class Durability : std::uint8_t { Volatile, TransientLocal };

struct TopicSpec {
  Topic topic;
  std::string_view name;        // DDS topic name, "panoptes/frames"
  std::string_view payload;     // protobuf message full name, for tools
  bool keyed;                   // Envelope.key identifies an instance
  Reliability reliability;
  Durability durability;
  std::int32_t depth;           // KEEP_LAST depth (per instance); never KEEP_ALL (docs/dds.md)
  double liveliness_lease_s;    // 0: infinite (automatic liveliness otherwise)
  double max_blocking_s;        // reliable writers block at most this long
};

// The table. Index by topic with spec().
const TopicSpec& spec(Topic t);
std::span<const TopicSpec> allTopics();
// By DDS name ("panoptes/frames") or short name ("frames"); nullopt if unknown.
std::optional<Topic> topicByName(std::string_view name);

}  // namespace panoptes::bus
