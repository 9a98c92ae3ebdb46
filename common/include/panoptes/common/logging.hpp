#pragma once
// One log format for every node: time, level, node id, message.
//   2026-12-13T09:46:25.123Z info  [tracker-cam1] started

#include <string>
#include <string_view>

#include <spdlog/spdlog.h>

namespace panoptes::logging {

// Parses "trace", "debug", "info", "warn", "error", "critical", "off".
// Throws std::invalid_argument naming the value when it is not one of them.
spdlog::level::level_enum parseLevel(std::string_view name);

// Sets the default logger: stderr, the project's format, `node_id` in it.
// protobuf's own log lines go to it too, at most one a second.
void init(std::string_view node_id, spdlog::level::level_enum level = spdlog::level::info);

}  // namespace panoptes::logging
