#pragma once
// alarm_node's adapter: Targets3D in, rules evaluated by the alarm core,
// alarms out on the alarms topic and to every configured sink. Camera
// health comes from the status topic (camera nodes' own reports).
#include <atomic>
#include <map>
#include <thread>
#include <mutex>

#include "panoptes/alarm/engine.hpp"
#include "panoptes/alarm/sinks.hpp"
#include "panoptes/common/node.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"

namespace panoptes::alarm_node {

void addFlags(Flags& flags);

class AlarmNode final : public Node {
 public:
  explicit AlarmNode(NodeContext& ctx);
  ~AlarmNode() override;
  void start() override;
  void stop() override;
  void fillStatus(msg::NodeStatus& status) override;

 private:
  void onTargets(bus::Sample<msg::Targets3D>&& s);
  void onStatus(bus::Sample<msg::NodeStatus>&& s);
  void runTicker();
  alarm::StepContext context(std::int64_t time_ns);
  void emit(const std::vector<msg::Alarm>& alarms, std::int64_t stamp_ns);

  NodeContext& ctx_;
  std::unique_ptr<alarm::Engine> engine_;
  std::unique_ptr<alarm::SinkSet> sinks_;
  bus::Publisher<msg::Alarm> alarms_pub_;
  std::mutex engine_mutex_;  // the engine: steps and ticks come from two threads
  std::int64_t last_step_ns_ = 0;       // step clock of the last Targets3D
  std::int64_t last_step_wall_ns_ = 0;  // wall clock when it came
  std::thread ticker_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::map<std::string, std::int64_t> camera_seen_;  // camera id -> last RUNNING status time
  Percentiles step_ms_{512};
  Percentiles latency_ms_{512};
  RateMeter step_rate_{2.0};
  std::uint64_t raised_ = 0, cleared_ = 0;
  std::unique_ptr<bus::Subscriber<msg::NodeStatus>> status_sub_;
  std::unique_ptr<bus::Subscriber<msg::Targets3D>> targets_sub_;  // last: stopped first
};

}  // namespace panoptes::alarm_node
