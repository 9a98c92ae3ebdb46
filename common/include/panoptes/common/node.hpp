#pragma once
// What every node executable shares: the common flags, logging, the
// participant, status at 1 Hz, and a clean stop on SIGINT/SIGTERM.
//
//   int main(int argc, char** argv) {
//     return panoptes::runNode(argc, argv, {
//         .role = "tracker", .summary = "...", .needs_camera = true,
//         .make = [](panoptes::NodeContext& ctx) { return std::make_unique<TrackerNode>(ctx); }});
//   }

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "panoptes/bus/bus.hpp"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/status.pb.h"

namespace panoptes {

// A stop requested by SIGINT/SIGTERM (or in code). Signals are blocked in
// every thread and taken by a dedicated sigwait thread, which sets the flag
// and notifies the condition variable: safe, unlike doing it in a handler.
class ShutdownSignal {
 public:
  // Blocks SIGINT and SIGTERM in the calling thread (call before creating
  // any other thread, so they inherit the mask) and starts the waiter.
  static ShutdownSignal& install();

  void requestStop();
  bool stopRequested() const { return stop_.load(); }
  // Sleeps up to `d`; true if a stop was requested (before or meanwhile).
  template <class Rep, class Period>
  bool waitFor(std::chrono::duration<Rep, Period> d) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, d, [&] { return stop_.load(); });
  }
  void wait() {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return stop_.load(); });
  }
  int signalNumber() const { return signal_.load(); }

 private:
  ShutdownSignal() = default;
  std::atomic<bool> stop_{false};
  std::atomic<int> signal_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
};

// Counters of a subscriber or publisher, for NodeStatus.
// Hosts' clocks may disagree by this much. A message stamped further ahead
// of this host's clock would move a step clock into the future; nodes refuse
// it and count it as malformed.
inline constexpr double kMaxClockAheadS = 2.0;
// Why `time_ns` cannot be taken ("capture time 3600.0 s ahead of this
// host's clock"; `what` names the stamp), or empty when it can.
std::string aheadOfClock(std::int64_t time_ns, std::string_view what);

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

// What a node is given when it is built.
struct NodeContext {
  std::string role;
  std::string node_id;
  std::string camera_id;                   // --camera, for camera and tracker nodes
  std::optional<config::LoadedSite> site;  // --config
  bus::Participant& participant;
  ShutdownSignal& shutdown;
  const Flags& flags;                      // for node-specific options
};

// A node: starts its threads, stops them, reports its status.
class Node {
 public:
  virtual ~Node() = default;
  virtual void start() = 0;
  // Returns when the node's threads have ended.
  virtual void stop() = 0;
  // Called on the status thread: the node's state, detail, counters.
  virtual void fillStatus(msg::NodeStatus& status) = 0;
};

struct NodeSpec {
  std::string role;        // "camera", "tracker", "fusion", "alarm"
  std::string summary;     // one line for --help
  bool needs_camera = false;   // --camera is required
  bool needs_config = false;   // --config is required
  std::function<void(Flags&)> add_flags;   // node-specific options
  std::function<std::unique_ptr<Node>(NodeContext&)> make;
};

// Parses the common flags (--config, --camera, --node-id, --dds, --domain,
// --dds-profile, --partition, --log-level, --status-period), sets up
// logging, opens the participant, builds and starts the node, publishes
// status, and on SIGINT/SIGTERM stops everything. Returns the exit code:
// 0 on a clean stop, 2 on bad flags or config, 1 on a failure at run time.
int runNode(int argc, char** argv, const NodeSpec& spec);

// The participant options from the flags, the environment (PANOPTES_DDS,
// PANOPTES_DOMAIN, PANOPTES_PARTITION) and the site's dds section, in that
// order of precedence. Throws std::invalid_argument naming a bad value.
bus::ParticipantOptions participantOptions(const Flags& flags, const config::LoadedSite* site);
// Adds the DDS flags to a Flags (shared by the nodes and the tool).
void addDdsFlags(Flags& flags);

}  // namespace panoptes
