#include "panoptes/common/node_status.hpp"

#include <fstream>
#include <sys/resource.h>
#include <unistd.h>

#include "panoptes/common/time.hpp"

namespace panoptes {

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

void addTopicCounters(msg::NodeStatus& status, bus::Topic topic, const bus::SubscriberStats& s, double rate_hz) {
  auto* c = status.add_topics();
  fillCounters(c, topic, "sub", rate_hz);
  c->set_count(s.received);
  c->set_drops(s.drops + s.overflow);
  c->set_malformed(s.malformed);
  c->set_elements_dropped(s.elements_dropped);
  c->set_last_malformed(s.last_malformed);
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

}  // namespace panoptes
