#pragma once
// The 2-D tracker of one camera: background subtraction and blob filtering
// give births and corrections, template matching (or dominant colour) in a
// window around each track's Kalman prediction keeps the tracks through
// occlusions and merges, the Hungarian algorithm associates detections to
// tracks. A target's clean detection (no other track touches it, about
// its size) is its reported box; a template match with no detection of its
// own on a track that has one is a hidden target finding its occluder, so
// that track coasts; a track held by clean detections while its template
// finds nothing starts a new template and anchor. One step function: a
// frame and its capture time in, tracks out. No clock is read and nothing
// is logged here.

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "panoptes/config/tracker.pb.h"
#include "panoptes/geometry/box.hpp"
#include "panoptes/tracker/detection.hpp"
#include "panoptes/tracker/track.hpp"

namespace panoptes::tracker {

// Checks every setting once; the first bad one is returned.
std::optional<Error> checkConfig(const config::TrackerConfig& config);

class Tracker {
 public:
  // Refuses bad settings (even blur kernel, thresholds out of range, ...).
  // In MODE_TEMPLATE_ONLY the templates (BGR or gray patches, e.g. a face
  // cropped from the first frame) are required; they are ignored otherwise.
  // With `person_size` (from the camera's calibration, see geometry.hpp)
  // blobs of people side by side are split by the expected width of one.
  static Expected<Tracker> create(const config::TrackerConfig& config,
                                std::vector<cv::Mat> templates = {}, PersonSize person_size = {});

  Tracker(Tracker&&) noexcept;
  Tracker& operator=(Tracker&&) noexcept;
  ~Tracker();

  // One frame (CV_8UC3 BGR, or CV_8UC1 gray: no colour tracking then) taken
  // at capture_time_ns (any monotonic clock, ns). Returns the live tracks of
  // this frame (tentative, confirmed, coasting) and, once, those that ended.
  // Frames must all have the same size; a frame of another size restarts the
  // tracker (tracks are dropped, ids keep counting). The frame is read
  // during the call only: the caller may draw on it or free it afterwards.
  Tracks update(const cv::Mat& frame, std::int64_t capture_time_ns);

  // The foreground mask of the last frame after thresholding and morphology,
  // at the background model's resolution (empty in MODE_TEMPLATE_ONLY).
  const cv::Mat& foreground() const;
  std::int64_t frames() const;  // frames processed

 private:
  struct Impl;
  explicit Tracker(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The bottom centre of a box: where the target stands.
inline cv::Point2d footPoint(const cv::Rect2d& box) { return {box.x + box.width / 2, box.y + box.height}; }
using geometry::iou;  // the one definition, panoptes/geometry/box.hpp

}  // namespace panoptes::tracker
