#pragma once
// tracker_node's adapter: frames of one camera in, Tracks2D out. It owns a
// tracker::Tracker (the core), which does all detection and tracking; the
// adapter decodes each frame for it, publishes its tracks, writes them to
// the --mot file, hands frame and tracks to the recorder (--record, off the
// tracking path: recorder.hpp) and, with --annotate, draws them (boxes,
// ids, methods, paths) on the frame and encodes the annotated video live.
#include <atomic>
#include <fstream>
#include <memory>
#include <optional>
#include <mutex>
#include <thread>

#include <opencv2/videoio.hpp>

#include "panoptes/common/frame_codec.hpp"
#include "panoptes/common/frame_gate.hpp"
#include "panoptes/common/heap_trim.hpp"
#include "panoptes/common/node.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/common/track_overlay.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/tracker/tracker.hpp"
#include "panoptes/tracks2d.pb.h"
#include "recorder.hpp"

namespace panoptes::tracker_node {

// Node-specific flags: --record FILE (the camera's recording: frames as
// JPEG with their tracks), --record-quality Q, --annotate FILE (the annotated
// video drawn and encoded live: costs more than tracking), --mot FILE
// (MOTChallenge results of this camera), --queue N (frames waiting, default
// 8), --threads N (OpenCV threads, default 1).
void addFlags(Flags& flags);

class TrackerNode final : public Node {
 public:
  explicit TrackerNode(NodeContext& ctx);  // throws on a bad tracker config
  ~TrackerNode() override;
  void start() override;
  void stop() override;
  void fillStatus(msg::NodeStatus& status) override;

  // Where a frame's time went, stage by stage (kStages), since the last
  // status (or since start when no status was asked for: a bench's view).
  std::vector<StageProfile::Figures> profile() const;
  // The stages of a frame, in order: the bus hop (the camera's write to
  // delivery here), the payload's parse and checks, the wait in the queue,
  // the cv::Mat of the frame (a wrap of raw bytes, or a JPEG decode), the
  // core's update, building and publishing Tracks2D, the --mot lines, and
  // with --annotate drawing on the frame and writing it to the video; "frame"
  // is the whole, from the camera's write to the end of the last stage.
  // "record" is --record's work per frame (one JPEG encode of a raw frame,
  // the write), done in the recorder's thread and so not part of "frame".
  enum Stage : std::size_t { kReceive, kParse, kQueue, kDecode, kTrack, kPublish, kMot, kDraw, kEncode, kFrame, kRecord };

 private:
  void run();
  void process(bus::Sample<msg::Frame>& frame);  // may draw on the frame (--annotate)
  void annotate(cv::Mat& image, const msg::Tracks2D& tracks, Nanos* took);

  NodeContext& ctx_;
  std::string camera_id_;
  config::TrackerConfig config_;
  tracker::Tracker tracker_;
  PictureRepeats repeats_;  // Tracks2D.same_picture_frames (the worker's own)
  bus::Subscriber<msg::Frame> frames_;
  bus::Publisher<msg::Tracks2D> tracks_pub_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::optional<HeapTrim> heap_trim_;  // the worker's own; none: --trim-after 0
  std::atomic<std::uint64_t> heap_trims_{0};

  mutable std::mutex mutex_;  // the figures below, read by the status thread
  RateMeter in_rate_{2.0};
  RateMeter out_rate_{2.0};
  Percentiles processing_ms_{512};
  Percentiles latency_ms_{512};
  StageProfile stages_;
  std::size_t live_tracks_ = 0;
  std::uint64_t decode_errors_ = 0;
  // Frames refused after parsing and before the queue (another camera's,
  // another shape, stamped ahead, another writer), counted by reason.
  std::shared_ptr<FrameGate> gate_;  // what the frames subscriber refuses (shared with its check)
  std::uint64_t overflow_reported_ = 0;  // frames dropped as of the last status
  std::int64_t last_frame_wall_ns_ = 0;
  std::string last_error_;

  std::ofstream mot_;
  double mot_coast_s_ = 0;
  std::string annotate_path_;
  std::unique_ptr<cv::VideoWriter> video_;
  TrackOverlay overlay_;
  cv::Mat canvas_;  // a gray frame's BGR copy, for drawing
  std::unique_ptr<FrameRecorder> recorder_;  // --record
  std::int64_t record_cpu_ns_ = 0;           // its thread's CPU time at the last status
  Nanos record_cpu_at_ = 0;                  // steady time of the last status
};

}  // namespace panoptes::tracker_node
