#include "panoptes/common/logging.hpp"

#include <cstdint>
#include <mutex>
#include <stdexcept>

#include <google/protobuf/stubs/logging.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "panoptes/common/time.hpp"

namespace panoptes::logging {

namespace {

// protobuf's own log lines (it reports, for one, every string field with
// invalid UTF-8 in a payload it parses) go to the project's log, at most
// one a second with the count of those not shown since: a sender of bad
// payloads must not flood the log past the bus's rate-limited report of
// malformed samples (found by tests/fuzz/fuzz_payload: a line per sample).
void protobufLog(google::protobuf::LogLevel level, const char* file, int line, const std::string& message) {
  static std::mutex mutex;
  static std::int64_t last_ns = 0;
  static std::uint64_t suppressed = 0;
  const bool fatal = level == google::protobuf::LOGLEVEL_FATAL;
  std::uint64_t not_shown = 0;
  {
    std::lock_guard lock(mutex);
    const std::int64_t now = steadyNs();
    if (!fatal && last_ns != 0 && now - last_ns < kNsPerSecond) {
      ++suppressed;
      return;
    }
    last_ns = now;
    not_shown = suppressed;
    suppressed = 0;
  }
  const auto to = fatal ? spdlog::level::critical
                  : level == google::protobuf::LOGLEVEL_INFO ? spdlog::level::debug
                                                             : spdlog::level::warn;
  spdlog::log(to, "protobuf ({}:{}): {}{}", file, line, message,
              not_shown ? " (" + std::to_string(not_shown) + " protobuf messages not shown in the last second)" : "");
}

}  // namespace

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
  google::protobuf::SetLogHandler(&protobufLog);
}

}  // namespace panoptes::logging
