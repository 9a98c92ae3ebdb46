#pragma once
// NodeStatus of a node: published every period on its own thread, with the
// counters of its topics.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "panoptes/bus/bus.hpp"
#include "panoptes/bus/typed.hpp"
#include "panoptes/status.pb.h"

namespace panoptes {

// Counters of a subscriber or publisher, for NodeStatus.
void addTopicCounters(msg::NodeStatus& status, bus::Topic topic, const bus::SubscriberStats& s,
                      double rate_hz);
void addTopicCounters(msg::NodeStatus& status, bus::Topic topic, std::uint64_t published,
                      double rate_hz);

// Publishes NodeStatus every period on its own thread; the node fills in its
// part through `fill` (called on that thread). Publishes STOPPING when
// destroyed.
class StatusReporter {
 public:
  using Fill = std::function<void(msg::NodeStatus&)>;
  StatusReporter(bus::Participant& participant, std::string node_id, std::string role,
                 double period_s, Fill fill);
  ~StatusReporter();
  StatusReporter(const StatusReporter&) = delete;
  StatusReporter& operator=(const StatusReporter&) = delete;

  void publishNow();
  std::uint64_t published() const { return publisher_.published(); }

 private:
  void run();
  msg::NodeStatus make(msg::NodeState state);

  bus::Publisher<msg::NodeStatus> publisher_;
  std::string node_id_;
  std::string role_;
  std::chrono::nanoseconds period_;
  Fill fill_;
  std::int64_t started_ns_;
  std::string host_;
  std::string vendor_;  // "fastdds" or "cyclonedds"
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  double last_cpu_s_ = 0;
  std::int64_t last_cpu_wall_ns_ = 0;
  std::thread thread_;
};

}  // namespace panoptes
