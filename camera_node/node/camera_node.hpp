#pragma once
// camera_node's adapter: a frame source (sources::FrameSource, the core)
// paced in real time, each frame encoded and published on panoptes/frames.
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "panoptes/common/node.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/sources/source.hpp"

namespace panoptes::camera_node {

// --exit-at-end: stop the node when the source has no more frames.
void addFlags(Flags& flags);

class CameraNode final : public Node {
 public:
  explicit CameraNode(NodeContext& ctx);  // throws when the source cannot work at all
  ~CameraNode() override;
  void start() override;
  void stop() override;
  void fillStatus(msg::NodeStatus& status) override;

 private:
  void run();
  void publish(sources::SourceFrame& frame);
  bool sleepUntilWall(Nanos wall_ns);

  NodeContext& ctx_;
  config::Camera camera_;
  std::unique_ptr<sources::FrameSource> source_;
  bus::Publisher<msg::Frame> frames_pub_;
  bool exit_at_end_ = false;
  double wait_subscriber_s_ = 0;
  std::string describe_;   // fixed at start: the status thread reads these
  double nominal_fps_ = 0;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;

  std::mutex mutex_;  // the figures below, read by the status thread
  RateMeter rate_{2.0};
  std::uint64_t seq_ = 0;
  std::uint64_t encode_errors_ = 0;
  int reconnects_ = 0;
  std::uint64_t gaps_ = 0;
  double last_gap_s_ = 0;
  sources::SourceState state_ = sources::SourceState::kOk;
  std::string message_;
  msg::Frame frame_;  // reused: its data buffer keeps its capacity
};

}  // namespace panoptes::camera_node
