#include "panoptes/common/logging.hpp"

#include <stdexcept>

#include <spdlog/sinks/stdout_color_sinks.h>

namespace panoptes::logging {

spdlog::level::level_enum parseLevel(std::string_view name) {
  static constexpr std::pair<std::string_view, spdlog::level::level_enum> kLevels[] = {
      {"trace", spdlog::level::trace}, {"debug", spdlog::level::debug},
      {"info", spdlog::level::info},   {"warn", spdlog::level::warn},
      {"warning", spdlog::level::warn}, {"error", spdlog::level::err},
      {"critical", spdlog::level::critical}, {"off", spdlog::level::off}};
  for (const auto& [n, l] : kLevels)
    if (n == name) return l;
  throw std::invalid_argument("unknown log level '" + std::string(name) +
                              "' (expected trace, debug, info, warn, error, critical or off)");
}

void init(std::string_view node_id, spdlog::level::level_enum level) {
  spdlog::drop(std::string(node_id));
  auto logger = spdlog::stderr_color_mt(std::string(node_id));
  // UTC time with ms, level, node id, message: the same for every node.
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%eZ %^%-5l%$ [%n] %v", spdlog::pattern_time_type::utc);
  logger->set_level(level);
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(std::move(logger));
}

}  // namespace panoptes::logging
