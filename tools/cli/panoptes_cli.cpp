// panoptes: the operator's command-line tool (like `ros2 topic`).
//   panoptes topic list [--wait S]
//   panoptes topic echo TOPIC [--count N] [--timeout S] [--no-data]
//   panoptes topic hz TOPIC [--duration S]
//   panoptes config check FILE
#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <set>
#include <memory>
#include <thread>

#include "security_check.hpp"
#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/logging.hpp"
#include "panoptes/common/node.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

constexpr const char* kUsage =
    "Usage: panoptes COMMAND ...\n\n"
    "Commands:\n"
    "  topic list [--wait S]                  topics seen on the domain, with writers and readers\n"
    "  topic echo TOPIC [--count N] [--timeout S] [--no-data]\n"
    "                                         print samples as JSON lines (frames: pixel data elided)\n"
    "  topic hz TOPIC [--duration S]          sample rate, per key and in total\n"
    "  config check FILE                      parse and check a site file; exit 0 when it is good\n"
    "  config cameras FILE                    the ids of the site's enabled cameras, one per line\n"
    "  config dds FILE                        the site's DDS vendor (any: none named) and 'secured' or 'plain'\n"
    "  monitor [--seconds S] [--record FILE]  alarms as they happen and a live one-line status\n\n"
    "TOPIC is frames, tracks2d, targets3d, alarms, status or alarm_acks (or the full name, panoptes/frames).\n"
    "Common options: --dds VENDOR --domain ID --dds-profile FILE --partition NAME --log-level LEVEL\n";

// `panoptes config NAME FILE`: the site, loaded and checked, or an error
// told on stderr.
std::optional<config::LoadedSite> siteArgument(const char* name, int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "panoptes config " << name << ": give exactly one FILE\n";
    return std::nullopt;
  }
  config::LoadResult r = config::loadSite(argv[1]);
  if (!r.ok()) {
    std::cerr << r.errors.str();
    return std::nullopt;
  }
  return std::move(r.site);
}

// The ids of a site's enabled cameras, one per line (for scripts).
int configCameras(int argc, char** argv) {
  const auto site = siteArgument("cameras", argc, argv);
  if (!site) return argc != 2 ? 2 : 1;
  for (const auto& c : site->site.cameras())
    if (c.enabled()) std::cout << c.id() << "\n";
  return 0;
}

// The site's DDS vendor ("any" when it names none) and "secured" or
// "plain" (for scripts: a secured site's nodes must all use its vendor).
int configDds(int argc, char** argv) {
  const auto site = siteArgument("dds", argc, argv);
  if (!site) return argc != 2 ? 2 : 1;
  const auto& dds = site->site.dds();
  std::cout << (dds.vendor().empty() ? "any" : dds.vendor()) << " " << (dds.security_dir().empty() ? "plain" : "secured")
            << "\n";
  return 0;
}

int configCheck(int argc, char** argv) {
  Flags flags("panoptes config check", "Parse and check a site (or scenario) file.");
  flags.positionalHelp("FILE");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  if (flags.positional().size() != 1) {
    std::cerr << "panoptes config check: give exactly one FILE\n";
    return 2;
  }
  config::LoadResult r = config::loadSite(flags.positional()[0]);
  if (!r.ok()) {
    std::cerr << r.errors.str();
    std::cerr << r.errors.items().size() << " error(s)\n";
    return 1;
  }
  std::vector<std::string> warnings;
  const auto security = cli::checkSecurity(*r.site, &warnings);
  for (const auto& w : warnings) std::cerr << "warning: " << w << "\n";
  if (!security.empty()) {
    for (const auto& e : security) std::cerr << e << "\n";
    std::cerr << security.size() << " error(s) in the DDS-Security files\n";
    return 1;
  }
  const auto& s = r.site->site;
  std::cout << flags.positional()[0] << ": ok: site '" << s.name() << "', " << s.cameras_size() << " camera(s), "
            << s.zones_size() << " zone(s), " << s.tripwires_size() << " tripwire(s), " << s.rules_size()
            << " rule(s), " << s.sinks_size() << " sink(s)"
            << (s.dds().security_dir().empty() ? std::string()
                                               : ", DDS-Security for " + std::to_string(cli::siteIdentities(s).size()) +
                                                     " identities (" + s.dds().vendor() + " only)")
            << "\n";
  return 0;
}

struct Bus {
  std::unique_ptr<bus::Participant> participant;
};

Flags topicFlags(const std::string& cmd, const std::string& summary) {
  Flags f("panoptes topic " + cmd, summary);
  addDdsFlags(f);
  f.option("config", "FILE", "site file (for its dds section)").option("log-level", "LEVEL", "log level", "warn");
  return f;
}

std::unique_ptr<bus::Participant> openBus(const Flags& flags) {
  std::optional<config::LoadedSite> site;
  if (flags.isSet("config")) site = config::loadSiteOrThrow(flags.get("config"));
  logging::init("panoptes", logging::parseLevel(flags.get("log-level")));
  bus::ParticipantOptions o = participantOptions(flags, site ? &*site : nullptr);
  o.name = "panoptes-cli";
  return bus::Participant::open(o);
}

int topicList(int argc, char** argv) {
  Flags flags = topicFlags("list", "List the topics seen on the domain.");
  flags.option("wait", "SECONDS", "how long to listen for endpoints", "2");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  auto wait = flags.getDouble("wait", std::cerr);
  if (!wait) return 2;
  auto p = openBus(flags);
  ShutdownSignal::install().waitFor(std::chrono::milliseconds(static_cast<long>(*wait * 1000)));
  auto topics = p->discoveredTopics();
  if (topics.empty()) {
    std::cout << "no topics seen (vendor " << bus::vendorName(p->vendor()) << ", domain " << p->options().domain_id << ")\n";
    return 0;
  }
  for (const auto& t : topics)
    std::cout << t.name << "  [" << t.type << "]  writers " << t.writers << "  readers " << t.readers << "\n";
  return 0;
}

// Runs `body` with a subscriber of the right message type for `topic`, on
// `channels` of it.
template <class F>
void withSubscriber(bus::Participant& p, bus::Topic topic, const bus::Channels& channels, F&& body) {
  switch (topic) {
    case bus::Topic::Frames: { bus::Subscriber<msg::Frame> s(p, topic, {}, 64, channels); body(s); break; }
    case bus::Topic::Tracks2D: { bus::Subscriber<msg::Tracks2D> s(p, topic, {}, 64, channels); body(s); break; }
    case bus::Topic::Targets3D: { bus::Subscriber<msg::Targets3D> s(p, topic, {}, 64, channels); body(s); break; }
    case bus::Topic::Alarms: { bus::Subscriber<msg::Alarm> s(p, topic, {}, 64, channels); body(s); break; }
    case bus::Topic::Status: { bus::Subscriber<msg::NodeStatus> s(p, topic, {}, 64, channels); body(s); break; }
    case bus::Topic::AlarmAcks: { bus::Subscriber<msg::AlarmAck> s(p, topic, {}, 64, channels); body(s); break; }
  }
}

// --channel A,B (frames: camera ids): those channels; unset: all of them.
void addChannelFlag(Flags& flags) {
  flags.option("channel", "NAMES", "only these channels, comma-separated (frames: camera ids); default all");
}
std::optional<bus::Channels> channelsArg(const Flags& flags, const std::string& cmd) {
  if (!flags.isSet("channel")) return bus::Channels::all();
  std::vector<std::string> names;
  const std::string v = flags.get("channel");
  for (std::size_t from = 0;;) {
    const auto comma = v.find(',', from);
    names.push_back(v.substr(from, comma == std::string::npos ? std::string::npos : comma - from));
    if (comma == std::string::npos) break;
    from = comma + 1;
  }
  try {
    return bus::Channels::of(std::move(names));
  } catch (const std::invalid_argument& e) {
    std::cerr << "panoptes topic " << cmd << ": --channel '" << v << "': " << e.what() << "\n";
    return std::nullopt;
  }
}

std::optional<bus::Topic> topicArg(const Flags& flags, const std::string& cmd) {
  if (flags.positional().size() != 1) {
    std::cerr << "panoptes topic " << cmd << ": give exactly one TOPIC (frames, tracks2d, targets3d, alarms, status)\n";
    return std::nullopt;
  }
  auto t = bus::topicByName(flags.positional()[0]);
  if (!t) std::cerr << "panoptes topic " << cmd << ": unknown topic '" << flags.positional()[0] << "'\n";
  return t;
}

int topicEcho(int argc, char** argv) {
  Flags flags = topicFlags("echo", "Print each sample of a topic as one JSON line.");
  flags.positionalHelp("TOPIC")
      .option("count", "N", "stop after N samples (0: until Ctrl-C)", "0")
      .option("timeout", "SECONDS", "stop after this long (0: no limit)", "0")
      .flag("no-data", "leave out frame pixel data (the default for frames)")
      .flag("with-data", "include frame pixel data (base64)");
  addChannelFlag(flags);
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  auto topic = topicArg(flags, "echo");
  auto count = flags.getInt("count", std::cerr);
  auto timeout = flags.getDouble("timeout", std::cerr);
  auto channels = channelsArg(flags, "echo");
  if (!topic || !count || !timeout || !channels) return 2;
  ShutdownSignal& stop = ShutdownSignal::install();
  auto p = openBus(flags);
  const bool with_data = flags.isSet("with-data");
  const Nanos end = *timeout > 0 ? steadyNs() + fromSeconds(*timeout) : 0;
  long long n = 0;
  int code = 0;
  withSubscriber(*p, *topic, *channels, [&](auto& sub) {
    google::protobuf::util::JsonPrintOptions opt;
    opt.preserve_proto_field_names = true;
    while (!stop.stopRequested() && (*count == 0 || n < *count)) {
      if (end && steadyNs() > end) {
        if (n == 0) code = 1;
        break;
      }
      auto s = sub.wait(100ms);
      if (!s) continue;
      if constexpr (std::is_same_v<std::decay_t<decltype(s->msg)>, msg::Frame>) {
        if (!with_data) s->msg.set_data("<" + std::to_string(s->msg.data().size()) + " bytes>");
      }
      std::string json;
      (void)google::protobuf::util::MessageToJsonString(s->msg, &json, opt);
      std::cout << "{\"key\":\"" << s->info.key << "\",\"seq\":" << s->info.seq << ",\"stamp_ns\":" << s->info.stamp_ns
                << ",\"latency_ms\":" << toMs(s->info.receive_ns - s->info.stamp_ns) << ",\"msg\":" << json << "}\n"
                << std::flush;
      ++n;
    }
  });
  return code;
}

int topicHz(int argc, char** argv) {
  Flags flags = topicFlags("hz", "Measure the sample rate of a topic.");
  flags.positionalHelp("TOPIC").option("duration", "SECONDS", "how long to measure", "5");
  addChannelFlag(flags);
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  auto topic = topicArg(flags, "hz");
  auto duration = flags.getDouble("duration", std::cerr);
  auto channels = channelsArg(flags, "hz");
  if (!topic || !duration || *duration <= 0 || !channels) return 2;
  ShutdownSignal& stop = ShutdownSignal::install();
  auto p = openBus(flags);
  std::map<std::string, std::pair<std::uint64_t, Nanos>> per_key;  // count, first receive
  std::uint64_t total = 0, drops = 0;
  Nanos first = 0, last = 0;
  withSubscriber(*p, *topic, *channels, [&](auto& sub) {
    const Nanos end = steadyNs() + fromSeconds(*duration);
    while (!stop.stopRequested() && steadyNs() < end) {
      auto s = sub.wait(100ms);
      if (!s) continue;
      const Nanos now = steadyNs();
      if (!first) first = now;
      last = now;
      ++total;
      auto& k = per_key[s->info.key];
      if (!k.first) k.second = now;
      ++k.first;
    }
    drops = sub.stats().drops;
  });
  const double span = toSeconds(last - first);
  std::cout << bus::spec(*topic).name << ": " << total << " samples";
  if (total > 1 && span > 0) std::cout << ", " << static_cast<double>(total - 1) / span << " Hz";
  std::cout << ", " << drops << " dropped (sequence gaps)\n";
  for (const auto& [key, k] : per_key) {
    const double ks = toSeconds(last - k.second);
    std::cout << "  " << (key.empty() ? "<no key>" : key) << ": " << k.first << " samples";
    if (k.first > 1 && ks > 0) std::cout << ", " << static_cast<double>(k.first - 1) / ks << " Hz";
    std::cout << "\n";
  }
  return total > 0 ? 0 : 1;
}


// The operator's view: every alarm as it happens, and once a second one
// line with node health, frame rates, targets and latency.
int monitor(int argc, char** argv) {
  Flags flags = topicFlags("monitor", "Print alarms as they happen and a live one-line status.");
  flags.option("seconds", "S", "stop after S seconds (0: until Ctrl-C)", "0")
      .option("record", "FILE", "also write every Targets3D, Alarm and AlarmAck as JSON lines to FILE")
      .option("expect-nodes", "N", "number of nodes expected (for the up count)", "0");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  auto seconds = flags.getDouble("seconds", std::cerr);
  auto expect = flags.getInt("expect-nodes", std::cerr);
  if (!seconds || !expect) return 2;
  ShutdownSignal& stop = ShutdownSignal::install();
  auto p = openBus(flags);
  std::ofstream record;
  if (flags.isSet("record")) {
    record.open(flags.get("record"));
    if (!record) throw std::runtime_error("--record: cannot write '" + flags.get("record") + "'");
  }
  google::protobuf::util::JsonPrintOptions jopt;
  jopt.preserve_proto_field_names = true;
  std::mutex mutex;
  std::map<std::string, msg::NodeStatus> nodes;
  std::map<std::string, Nanos> node_seen;
  msg::Targets3D last_targets;
  Percentiles alarm_latency, target_latency;
  std::uint64_t raised = 0, cleared = 0;
  std::set<std::string> active;
  bus::Subscriber<msg::NodeStatus> status(*p, bus::Topic::Status, [&](bus::Sample<msg::NodeStatus>&& s) {
    std::lock_guard lock(mutex);
    node_seen[s.msg.node_id()] = steadyNs();
    nodes[s.msg.node_id()] = std::move(s.msg);
  });
  bus::Subscriber<msg::Targets3D> targets(*p, bus::Topic::Targets3D, [&](bus::Sample<msg::Targets3D>&& s) {
    std::lock_guard lock(mutex);
    target_latency.add(toMs(s.info.receive_ns - s.info.stamp_ns));
    if (record.is_open()) {
      std::string json;
      (void)google::protobuf::util::MessageToJsonString(s.msg, &json, jopt);
      record << "{\"targets3d\":" << json << "}\n";
    }
    last_targets = std::move(s.msg);
  });
  bus::Subscriber<msg::Alarm> alarms(*p, bus::Topic::Alarms, [&](bus::Sample<msg::Alarm>&& s) {
    std::lock_guard lock(mutex);
    const auto& a = s.msg;
    if (a.state() == msg::RAISED) { ++raised; active.insert(a.alarm_id()); alarm_latency.add(toMs(s.info.receive_ns - s.info.stamp_ns)); }
    if (a.state() == msg::CLEARED) { ++cleared; active.erase(a.alarm_id()); }
    if (a.state() != msg::UPDATED) {
      std::string targets_s;
      for (auto id : a.target_ids()) targets_s += (targets_s.empty() ? "" : ",") + std::to_string(id);
      std::printf("%s  ALARM %-7s %-14s %-12s target %s at (%.1f, %.1f)  %s\n", formatIso(a.time_ns()).c_str() + 11,
                  a.state() == msg::RAISED ? "RAISED" : "CLEARED", a.rule_kind().c_str(), a.rule_id().c_str(),
                  targets_s.empty() ? "-" : targets_s.c_str(), a.where().x(), a.where().y(), a.message().c_str());
      std::fflush(stdout);
    }
    if (record.is_open()) {
      std::string json;
      (void)google::protobuf::util::MessageToJsonString(a, &json, jopt);
      record << "{\"alarm\":" << json << "}\n";
    }
  });
  // Operators' acknowledgements and comments (written by consoles).
  bus::Subscriber<msg::AlarmAck> acks(*p, bus::Topic::AlarmAcks, [&](bus::Sample<msg::AlarmAck>&& s) {
    std::lock_guard lock(mutex);
    const auto& a = s.msg;
    std::printf("%s  %-13s %s by %s%s%s\n", formatIso(a.time_ns()).c_str() + 11,
                a.kind() == msg::ACKNOWLEDGE ? "ACKNOWLEDGED" : "COMMENT", a.alarm_id().c_str(), a.user().c_str(),
                a.comment().empty() ? "" : ": ", a.comment().c_str());
    std::fflush(stdout);
    if (record.is_open()) {
      std::string json;
      (void)google::protobuf::util::MessageToJsonString(a, &json, jopt);
      record << "{\"alarm_ack\":" << json << "}\n";
    }
  });
  const Nanos end = *seconds > 0 ? steadyNs() + fromSeconds(*seconds) : 0;
  while (!stop.waitFor(std::chrono::seconds(1))) {
    if (end && steadyNs() > end) break;
    std::lock_guard lock(mutex);
    int up = 0, degraded = 0;
    std::string cams, trks;
    double fusion_ms = 0;
    for (const auto& [id, s] : nodes) {
      if (steadyNs() - node_seen[id] > 3 * kNsPerSecond || s.state() == msg::STOPPING) continue;
      ++up;
      if (s.state() == msg::DEGRADED || s.state() == msg::OFFLINE) ++degraded;
      auto fps = s.metrics().find("fps");
      const std::string f = std::to_string(static_cast<int>(std::lround(fps != s.metrics().end() ? fps->second : 0.0)));
      if (s.role() == "camera") cams += (cams.empty() ? "" : " ") + f;
      if (s.role() == "tracker") trks += (trks.empty() ? "" : " ") + f;
      if (s.role() == "fusion") fusion_ms = s.latency_p50_ms();
    }
    int confirmed = 0;
    for (const auto& t : last_targets.targets())
      if (t.state() == msg::TARGET_CONFIRMED || t.state() == msg::TARGET_COASTING) ++confirmed;
    std::printf("%s  nodes %d%s up, %d degraded | camera fps [%s] | tracker fps [%s] | targets %d | alarms %zu active, %llu raised | latency to 3-D p50 %.0f ms (fusion says %.0f)\n",
                formatIso(wallNs()).c_str() + 11, up, *expect ? ("/" + std::to_string(*expect)).c_str() : "", degraded,
                cams.c_str(), trks.c_str(), confirmed, active.size(), static_cast<unsigned long long>(raised),
                target_latency.percentile(50), fusion_ms);
    std::fflush(stdout);
    target_latency.reset();
  }
  std::printf("monitor: %llu alarm(s) raised, %llu cleared\n", static_cast<unsigned long long>(raised),
              static_cast<unsigned long long>(cleared));
  return 0;
}

}  // namespace
}  // namespace panoptes

int main(int argc, char** argv) {
  using namespace panoptes;
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cout << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string group = argv[1];
  const std::string cmd = argc > 2 ? argv[2] : "";
  // Each sub-command parses argv from its own name on.
  char** sub_argv = argv + 2;
  const int sub_argc = argc - 2;
  try {
    if (group == "config" && cmd == "check") return configCheck(sub_argc, sub_argv);
    if (group == "config" && cmd == "cameras") return configCameras(sub_argc, sub_argv);
    if (group == "config" && cmd == "dds") return configDds(sub_argc, sub_argv);
    if (group == "topic" && cmd == "list") return topicList(sub_argc, sub_argv);
    if (group == "topic" && cmd == "echo") return topicEcho(sub_argc, sub_argv);
    if (group == "topic" && cmd == "hz") return topicHz(sub_argc, sub_argv);
    if (group == "monitor") return monitor(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::cerr << "panoptes " << group << " " << cmd << ": " << e.what() << "\n";
    return 1;
  }
  std::cerr << "panoptes: unknown command '" << group << (cmd.empty() ? "" : " " + cmd) << "'\n\n" << kUsage;
  return 2;
}
