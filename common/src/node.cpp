#include "panoptes/common/node.hpp"

#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <pthread.h>
#include <sys/resource.h>
#include <unistd.h>

#include "panoptes/common/logging.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes {

// ---------------------------------------------------------------- shutdown

ShutdownSignal& ShutdownSignal::install() {
  static ShutdownSignal* instance = [] {
    auto* s = new ShutdownSignal();  // lives for the process: the waiter thread uses it
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread([s, set] {
      for (int n = 0;; ++n) {
        int sig = 0;
        if (sigwait(&set, &sig) != 0) continue;
        if (n > 0) {
          // A second signal while stopping: the user means it.
          std::_Exit(128 + sig);
        }
        s->signal_ = sig;
        s->requestStop();
      }
    }).detach();
    return s;
  }();
  return *instance;
}

void ShutdownSignal::requestStop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
}

// ---------------------------------------------------------------- status

namespace {

void fillCounters(msg::TopicCounters* c, bus::Topic topic, const char* direction, double rate) {
  c->set_topic(std::string(bus::spec(topic).name));
  c->set_direction(direction);
  c->set_rate_hz(rate);
}

std::string hostName() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

double cpuSeconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

std::uint64_t rssBytes() {
  std::ifstream in("/proc/self/statm");
  std::uint64_t size = 0, resident = 0;
  in >> size >> resident;
  return resident * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
}

}  // namespace

std::string aheadOfClock(std::int64_t time_ns, std::string_view what) {
  const Nanos now = wallNs();
  if (time_ns <= now + fromSeconds(kMaxClockAheadS)) return {};
  return std::string(what) + " " + std::to_string(toSeconds(time_ns - now)) + " s ahead of this host's clock";
}

void addTopicCounters(msg::NodeStatus& status, bus::Topic topic, const bus::SubscriberStats& s, double rate_hz) {
  auto* c = status.add_topics();
  fillCounters(c, topic, "sub", rate_hz);
  c->set_count(s.received);
  c->set_drops(s.drops + s.overflow);
  c->set_malformed(s.malformed);
}

void addTopicCounters(msg::NodeStatus& status, bus::Topic topic, std::uint64_t published, double rate_hz) {
  auto* c = status.add_topics();
  fillCounters(c, topic, "pub", rate_hz);
  c->set_count(published);
}

StatusReporter::StatusReporter(bus::Participant& participant, std::string node_id, std::string role, double period_s,
                               Fill fill)
    : publisher_(participant, bus::Topic::Status),
      node_id_(std::move(node_id)),
      role_(std::move(role)),
      period_(std::chrono::nanoseconds(fromSeconds(period_s > 0 ? period_s : 1.0))),
      fill_(std::move(fill)),
      started_ns_(wallNs()),
      host_(hostName()),
      vendor_(bus::vendorName(participant.vendor())) {
  last_cpu_s_ = cpuSeconds();
  last_cpu_wall_ns_ = steadyNs();
  thread_ = std::thread([this] { run(); });
}

StatusReporter::~StatusReporter() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  const msg::NodeStatus last = make(msg::STOPPING);
  publisher_.publish(last, node_id_, last.time_ns());
  // The process exits right after; give readers a moment to acknowledge the
  // last word so monitors see STOPPING rather than a silent disappearance.
  publisher_.flush(std::chrono::milliseconds(300));
}

msg::NodeStatus StatusReporter::make(msg::NodeState state) {
  msg::NodeStatus s;
  s.set_node_id(node_id_);
  s.set_role(role_);
  s.set_host(host_);
  s.set_pid(static_cast<std::uint32_t>(getpid()));
  s.set_time_ns(wallNs());
  s.set_started_ns(started_ns_);
  s.set_state(msg::RUNNING);
  s.set_version(PANOPTES_VERSION);
  s.set_dds_vendor(vendor_);
  const double cpu = cpuSeconds();
  const std::int64_t now = steadyNs();
  const double dt = toSeconds(now - last_cpu_wall_ns_);
  if (dt > 0) s.set_cpu_percent(100.0 * (cpu - last_cpu_s_) / dt);
  last_cpu_s_ = cpu;
  last_cpu_wall_ns_ = now;
  s.set_rss_bytes(rssBytes());
  if (fill_ && state != msg::STOPPING) fill_(s);
  if (state == msg::STOPPING) s.set_state(msg::STOPPING);
  return s;
}

void StatusReporter::publishNow() {
  const msg::NodeStatus s = make(msg::RUNNING);
  publisher_.publish(s, node_id_, s.time_ns());
}

void StatusReporter::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    lock.unlock();
    publishNow();
    lock.lock();
    cv_.wait_for(lock, period_, [&] { return stop_; });
  }
}

// ---------------------------------------------------------------- flags

void addDdsFlags(Flags& flags) {
  flags.option("dds", "VENDOR", "DDS vendor: fastdds or cyclonedds (env PANOPTES_DDS; else the site's dds.vendor)")
      .option("domain", "ID", "DDS domain id 0..232 (env PANOPTES_DOMAIN; else the site's dds.domain_id)")
      .option("dds-profile", "FILE", "vendor XML profile (env PANOPTES_FASTDDS_PROFILE / PANOPTES_CYCLONEDDS_PROFILE; default: built-in loopback)")
      .option("partition", "NAME", "DDS partition isolating this site (env PANOPTES_PARTITION)");
}

bus::ParticipantOptions participantOptions(const Flags& flags, const config::LoadedSite* site) {
  bus::ParticipantOptions o;
  const config::DdsConfig dds = site ? site->site.dds() : config::DdsConfig();
  auto env = [](const char* n) -> std::string {
    const char* v = std::getenv(n);
    return v ? v : "";
  };
  // Vendor: flag, then environment, then site, then Cyclone DDS.
  if (flags.isSet("dds")) {
    auto v = bus::parseVendor(flags.get("dds"));
    if (!v) throw std::invalid_argument("--dds '" + flags.get("dds") + "' is not a DDS vendor (expected fastdds or cyclonedds)");
    o.vendor = *v;
  } else {
    auto site_vendor = bus::parseVendor(dds.vendor());
    o.vendor = bus::vendorFromEnv(site_vendor ? *site_vendor : bus::Vendor::CycloneDds);
  }
  std::string domain = flags.isSet("domain") ? flags.get("domain") : env("PANOPTES_DOMAIN");
  if (!domain.empty()) {
    char* end = nullptr;
    const long d = std::strtol(domain.c_str(), &end, 10);
    if (end == domain.c_str() || *end || d < 0 || d > 232)
      throw std::invalid_argument("DDS domain '" + domain + "' is not a number within 0..232");
    o.domain_id = static_cast<std::uint32_t>(d);
  } else {
    o.domain_id = dds.domain_id();
  }
  if (flags.isSet("dds-profile")) {
    o.profile_file = flags.get("dds-profile");
  } else if (env(o.vendor == bus::Vendor::FastDds ? "PANOPTES_FASTDDS_PROFILE" : "PANOPTES_CYCLONEDDS_PROFILE").empty() && site) {
    const std::string& p = o.vendor == bus::Vendor::FastDds ? dds.fastdds_profile() : dds.cyclonedds_profile();
    if (!p.empty()) o.profile_file = site->resolve(p).string();
  }
  o.partition = flags.isSet("partition") ? flags.get("partition") : (!env("PANOPTES_PARTITION").empty() ? env("PANOPTES_PARTITION") : dds.partition());
  return o;
}

// ---------------------------------------------------------------- runNode

int runNode(int argc, char** argv, const NodeSpec& spec) {
  ShutdownSignal& shutdown = ShutdownSignal::install();
  const std::string program = spec.role + "_node";
  Flags flags(program, spec.summary);
  flags.option("config", "FILE", "site deployment file (protobuf text format)")
      .option("camera", "ID", "camera id from the site config")
      .option("node-id", "ID", "node id on the status topic (default: ROLE or ROLE-CAMERA)")
      .option("log-level", "LEVEL", "trace, debug, info, warn, error", "info")
      .option("status-period", "SECONDS", "NodeStatus period (default: the site's status_period_s, 1 s)");
  addDdsFlags(flags);
  if (spec.add_flags) spec.add_flags(flags);

  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  if (!flags.positional().empty()) {
    std::cerr << program << ": unexpected argument '" << flags.positional().front() << "' (see --help)\n";
    return 2;
  }
  spdlog::level::level_enum level;
  try {
    level = logging::parseLevel(flags.get("log-level"));
  } catch (const std::exception& e) {
    std::cerr << program << ": --log-level: " << e.what() << "\n";
    return 2;
  }

  std::optional<config::LoadedSite> site;
  if (flags.isSet("config")) {
    config::LoadResult r = config::loadSite(flags.get("config"));
    if (!r.ok()) {
      std::cerr << program << ": bad config:\n" << r.errors.str();
      return 2;
    }
    site = std::move(r.site);
  } else if (spec.needs_config) {
    std::cerr << program << ": --config FILE is required (see --help)\n";
    return 2;
  }
  const std::string camera = flags.get("camera");
  if (spec.needs_camera && camera.empty()) {
    std::cerr << program << ": --camera ID is required (see --help)\n";
    return 2;
  }
  if (!camera.empty() && site && !config::findCamera(site->site, camera)) {
    std::cerr << program << ": camera '" << camera << "' is not in " << site->file.string() << "\n";
    return 2;
  }
  std::string node_id = flags.get("node-id");
  if (node_id.empty()) node_id = camera.empty() ? spec.role : spec.role + "-" + camera;
  logging::init(node_id, level);

  double period = site ? site->site.status_period_s() : 1.0;
  if (flags.isSet("status-period")) {
    auto p = flags.getDouble("status-period", std::cerr);
    if (!p || *p <= 0) {
      std::cerr << program << ": --status-period must be a positive number of seconds\n";
      return 2;
    }
    period = *p;
  }

  std::unique_ptr<bus::Participant> participant;
  try {
    bus::ParticipantOptions po = participantOptions(flags, site ? &*site : nullptr);
    po.name = node_id;
    participant = bus::Participant::open(po);
    spdlog::info("joined DDS domain {} with {}{}", po.domain_id, bus::vendorName(po.vendor),
                 po.partition.empty() ? "" : " (partition " + po.partition + ")");
  } catch (const std::invalid_argument& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("cannot join the bus: {}", e.what());
    return 1;
  }

  NodeContext ctx{spec.role, node_id, camera, std::move(site), *participant, shutdown, flags};
  std::unique_ptr<Node> node;
  try {
    node = spec.make(ctx);
  } catch (const std::exception& e) {
    spdlog::error("cannot start: {}", e.what());
    return 2;
  }
  int code = 0;
  {
    StatusReporter status(*participant, node_id, spec.role, period,
                          [&node](msg::NodeStatus& s) { node->fillStatus(s); });
    try {
      node->start();
      spdlog::info("started");
      shutdown.wait();
      if (shutdown.signalNumber() != 0) spdlog::info("stopping on signal {}", shutdown.signalNumber());
      else spdlog::info("stopping");
    } catch (const std::exception& e) {
      spdlog::error("failed: {}", e.what());
      code = 1;
    }
    node->stop();
  }
  node.reset();
  participant.reset();
  spdlog::info("stopped");
  return code;
}

}  // namespace panoptes
