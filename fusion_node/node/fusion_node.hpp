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
#include "panoptes/fusion/step_clock.hpp"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes::fusion_node {

void addFlags(Flags& flags);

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
  fusion::StepClock clock_;  // when to step (refuses capture times too far ahead)
  std::condition_variable wake_;
  std::unique_ptr<bus::Subscriber<msg::Tracks2D>> tracks_sub_;
  std::thread thread_;
  std::atomic<bool> stop_{false};

  RateMeter step_rate_{2.0};
  Percentiles step_ms_{512};
  Percentiles latency_ms_{512};
  std::size_t targets_ = 0;
  // Tracks2D refused after parsing: another camera's id under a camera's
  // key ("refused.tracks2d_key"), or a capture time more than the site's
  // max_clock_ahead_s ahead of this host's clock ("refused.tracks2d_ahead").
  std::uint64_t refused_key_ = 0, refused_ahead_ = 0;
  double max_clock_ahead_s_ = kDefaultMaxClockAheadS;
  std::set<std::string> known_;  // the site's enabled cameras
  std::vector<fusion::CameraTiming> timing_;
};

}  // namespace panoptes::fusion_node
