#pragma once
// Alarm snapshots: a JPEG of the target cut from a recent frame of a camera
// that saw it. Kept off the rule step: the node stores the latest encoded
// frame of each camera as it arrives (FrameStore: no decode, one frame per
// camera, only cameras the site calibrates) and cuts the snapshot after the
// step, outside the engine (SnapshotCutter::cut decodes one frame, crops,
// encodes). No DDS.
//
//   FrameStore frames(cutter.cameras());          // frame subscriber: frames.put(msg)
//   if (auto s = cutter.cut(target, frames)) { alarm.evidence.snapshot_jpeg = s->jpeg; ... }
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/common/clock_ahead.hpp"
#include "panoptes/config/site.pb.h"
#include "panoptes/frame.pb.h"
#include "panoptes/geometry/camera_model.hpp"

namespace panoptes::alarm {

// The latest frame of each wanted camera. Thread-safe; memory is one
// encoded frame per wanted camera; frames of other cameras are ignored.
// A frame whose capture time is more than `max_clock_ahead_s` ahead of the
// time it was received is refused and counted (refusedAhead()): kept, it
// would be "the latest" until its time came, and every genuine frame until
// then would be ignored as older (no snapshot for that camera).
class FrameStore {
 public:
  explicit FrameStore(std::set<std::string> cameras, double max_clock_ahead_s = kDefaultMaxClockAheadS)
      : wanted_(std::move(cameras)), max_ahead_s_(max_clock_ahead_s) {}
  const std::set<std::string>& cameras() const { return wanted_; }
  bool wants(const std::string& camera_id) const { return wanted_.count(camera_id) > 0; }
  // Keeps `frame`, received at `now_ns` (this host's wall clock), if its
  // camera is wanted and it is not older than the one held. Returns why it
  // was refused (a capture time too far ahead), "" otherwise.
  std::string put(std::shared_ptr<const msg::Frame> frame, std::int64_t now_ns);
  std::shared_ptr<const msg::Frame> latest(const std::string& camera_id) const;
  std::uint64_t refusedAhead() const;

 private:
  std::set<std::string> wanted_;
  double max_ahead_s_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const msg::Frame>> latest_;
  std::uint64_t refused_ahead_ = 0;
};

// What to cut: the target's foot point (world metres) and height.
struct SnapshotTarget {
  cv::Point3d position;
  double height_m = 0;               // 0: unknown (SnapshotOptions::default_height_m)
  std::vector<std::string> cameras;  // cameras that saw it, preferred in this order
  std::int64_t time_ns = 0;          // alarm time (capture-time clock)
};

struct SnapshotOptions {
  double default_height_m = 1.75;  // metres, when fusion gives no height
  double radius_m = 0.35;          // metres: half the width of the box cut around the body
  double margin = 0.15;            // fraction of the box added on each side
  double max_age_s = 1.0;          // a frame further than this from the alarm time is not used
  int jpeg_quality = 85;
  int min_size_px = 8;             // a crop smaller than this (either side) is not sent
};

struct SnapshotCut {
  std::string camera_id;
  std::string jpeg;
  cv::Rect box;                    // the crop in the frame, pixels
};

class SnapshotCutter {
 public:
  // Every camera of the site with a calibration (extrinsics); `errors` gets
  // one line per camera whose calibration is unusable (that camera is left out).
  static SnapshotCutter create(const config::Site& site, SnapshotOptions options,
                               std::vector<std::string>* errors);
  std::set<std::string> cameras() const;

  // The target's box in `camera`'s image of width x height (the frame may be
  // resized from the calibration's size); nullopt when behind the camera or
  // outside the image.
  std::optional<cv::Rect> boxIn(const std::string& camera, const SnapshotTarget& target, int width,
                                int height) const;
  // The crop from the camera (of target.cameras, with a recent frame in
  // `frames`) where the target's box is largest inside the image; nullopt
  // when none has one. Decodes one frame: call it off the rule step.
  std::optional<SnapshotCut> cut(const SnapshotTarget& target, const FrameStore& frames) const;

 private:
  SnapshotOptions options_;
  std::map<std::string, geometry::CameraModel> models_;
};

}  // namespace panoptes::alarm
