#include <algorithm>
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

std::string checkChannelName(std::string_view name, std::string_view what) {
  const bool channel = what == "channel";
  if (name.empty()) return channel ? std::string("a channel name is empty") : std::string();
  const auto bad = name.find_first_of("/*?[]\\");
  if (bad == std::string_view::npos) return "";
  return std::string(what) + " '" + std::string(name) + "' has '" + name[bad] + "', which a " + std::string(what) +
         " may not have ('/' separates the parts of a channel's DDS partition, <partition>/<topic>/<channel>;"
         " * ? [ ] \\ are wildcards)";
}

namespace {

void requireChannelName(std::string_view name) {
  if (auto why = checkChannelName(name); !why.empty()) throw std::invalid_argument(why);
}

// "<deployment>/<topic's short name>/" ("frames/" without a deployment).
std::string channelPrefix(std::string_view deployment, Topic topic) {
  const std::string_view name = spec(topic).name;
  std::string p = deployment.empty() ? std::string() : std::string(deployment) + "/";
  p += name.substr(name.find('/') + 1);
  return p + "/";
}

std::vector<std::string> base(std::string_view deployment) {
  if (deployment.empty()) return {};
  return {std::string(deployment)};
}

}  // namespace

Channels Channels::one(std::string name) { return of({std::move(name)}); }

Channels Channels::of(std::vector<std::string> names) {
  if (names.empty()) throw std::invalid_argument("a reader of channels needs at least one channel");
  for (const auto& n : names) requireChannelName(n);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  Channels c;
  c.names_ = std::move(names);
  return c;
}

Channels Channels::all() {
  Channels c;
  c.all_ = true;
  return c;
}

std::vector<std::string> writerPartitions(std::string_view deployment, Topic topic, std::string_view channel) {
  if (channel.empty()) return base(deployment);
  requireChannelName(channel);
  return {channelPrefix(deployment, topic) + std::string(channel)};
}

std::vector<std::string> readerPartitions(std::string_view deployment, Topic topic, const Channels& channels) {
  if (channels.none()) return base(deployment);
  const std::string prefix = channelPrefix(deployment, topic);
  if (channels.isAll()) {
    // The deployment's own partition too (writers without a channel); ""
    // is DDS's default partition when listed beside a pattern.
    return {std::string(deployment), prefix + "*"};
  }
  std::vector<std::string> v;
  for (const auto& n : channels.names()) v.push_back(prefix + n);
  return v;
}

std::unique_ptr<Participant> Participant::open(const ParticipantOptions& options) {
  if (options.domain_id > 232)
    throw std::runtime_error("DDS domain id " + std::to_string(options.domain_id) + " is out of range (0..232)");
  if (auto why = checkChannelName(options.partition, "partition"); !why.empty())
    throw std::runtime_error("DDS " + why);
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

std::string describePartitions(const std::vector<std::string>& partitions) {
  if (partitions.empty()) return "the default partition";
  std::string s;
  for (const auto& p : partitions) s += (s.empty() ? "'" : ", '") + p + "'";
  return s;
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
