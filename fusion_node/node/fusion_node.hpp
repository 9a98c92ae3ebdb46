#pragma once
// fusion_node's adapter: Tracks2D of every camera in, Targets3D out. It
// collects messages between steps and decides when a step is due; the
// fusion core does the rest.
#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "panoptes/common/node.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/fusion/fusion.hpp"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes::fusion_node {

void addFlags(Flags& flags);

// When to step: as soon as every live camera has reported up to the next
// step time, or when the slowest is later than the latency budget allows.
class StepClock {
 public:
  StepClock(double rate_hz, double budget_s, double camera_timeout_s)
      : period_ns_(fromSeconds(1.0 / rate_hz)), budget_ns_(fromSeconds(budget_s)), timeout_ns_(fromSeconds(camera_timeout_s)) {}
  void observe(const std::string& camera, Nanos capture_ns, Nanos wall_now);
  // The step time due now, if any (capture-time clock).
  std::optional<Nanos> due(Nanos wall_now);

 private:
  Nanos period_ns_, budget_ns_, timeout_ns_;
  struct Seen {
    Nanos newest_capture = 0;
    Nanos wall = 0;
  };
  std::map<std::string, Seen> cameras_;
  Nanos last_step_ = 0;
};

class FusionNode final : public Node {
 public:
  explicit FusionNode(NodeContext& ctx);
  ~FusionNode() override;
  void start() override;
  void stop() override;
  void fillStatus(msg::NodeStatus& status) override;

 private:
  void onTracks(bus::Sample<msg::Tracks2D>&& s);
  void run();
  void publish(const fusion::Targets& t);

  NodeContext& ctx_;
  config::FusionConfig config_;
  fusion::Fusion fusion_;
  bus::Publisher<msg::Targets3D> targets_pub_;
  std::mutex mutex_;  // pending_, clock_ and the figures
  fusion::Observations pending_;
  StepClock clock_;
  std::condition_variable wake_;
  std::unique_ptr<bus::Subscriber<msg::Tracks2D>> tracks_sub_;
  std::thread thread_;
  std::atomic<bool> stop_{false};

  RateMeter step_rate_{2.0};
  Percentiles step_ms_{512};
  Percentiles latency_ms_{512};
  std::size_t targets_ = 0;
  // Tracks2D refused after parsing: another camera's id under a camera's
  // key, or a capture time more than kMaxClockAheadS ahead of this host's clock.
  std::uint64_t refused_ = 0;
  std::set<std::string> known_;  // the site's enabled cameras
  std::vector<fusion::CameraTiming> timing_;
};

}  // namespace panoptes::fusion_node
