#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "backend.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::bus {

std::string_view vendorName(Vendor v) { return v == Vendor::FastDds ? "fastdds" : "cyclonedds"; }

std::optional<Vendor> parseVendor(std::string_view s) {
  if (s == "fastdds" || s == "fast" || s == "fastrtps") return Vendor::FastDds;
  if (s == "cyclonedds" || s == "cyclone") return Vendor::CycloneDds;
  return std::nullopt;
}

Vendor vendorFromEnv(Vendor fallback) {
  const char* env = std::getenv("PANOPTES_DDS");
  if (!env || !*env) return fallback;
  if (auto v = parseVendor(env)) return *v;
  throw std::invalid_argument(std::string("PANOPTES_DDS='") + env + "' is not a DDS vendor (expected fastdds or cyclonedds)");
}

std::unique_ptr<Participant> Participant::open(const ParticipantOptions& options) {
  if (options.domain_id > 232)
    throw std::runtime_error("DDS domain id " + std::to_string(options.domain_id) + " is out of range (0..232)");
  return options.vendor == Vendor::FastDds ? detail::openFastDds(options) : detail::openCycloneDds(options);
}

namespace detail {

std::string profileXml(const ParticipantOptions& options, std::string* origin) {
  std::string file = options.profile_file;
  if (file.empty()) {
    const char* env = std::getenv(options.vendor == Vendor::FastDds ? "PANOPTES_FASTDDS_PROFILE" : "PANOPTES_CYCLONEDDS_PROFILE");
    if (env && *env) file = env;
  }
  if (file.empty()) {
    if (origin) *origin = "built-in loopback profile";
    return options.vendor == Vendor::FastDds ? kFastDdsLoopbackXml : kCycloneDdsLoopbackXml;
  }
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + std::string(vendorName(options.vendor)) + " profile '" + file + "'");
  std::ostringstream s;
  s << in.rdbuf();
  if (origin) *origin = file;
  return s.str();
}

bool WriteFailureLog::shouldLog(std::uint64_t* suppressed) {
  const std::int64_t now = steadyNs();
  if (last_ns_ != 0 && now - last_ns_ < kNsPerSecond) {
    ++suppressed_;
    return false;
  }
  last_ns_ = now;
  *suppressed = suppressed_;
  suppressed_ = 0;
  return true;
}

std::vector<DiscoveredTopic> summarizeEndpoints(const std::map<std::string, DiscoveredEndpoint>& endpoints) {
  std::map<std::string, DiscoveredTopic> byName;
  for (const auto& [guid, e] : endpoints) {
    auto& d = byName[e.topic];
    d.name = e.topic;
    d.type = e.type;
    (e.writer ? d.writers : d.readers)++;
  }
  std::vector<DiscoveredTopic> out;
  for (auto& [n, d] : byName) out.push_back(d);
  return out;
}

}  // namespace detail
}  // namespace panoptes::bus
