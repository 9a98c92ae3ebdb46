#pragma once
// A camera's tracks drawn on its frame, the one drawing of Panoptes's
// annotated videos (tracker_node --annotate live, panoptes_report from a
// recording afterwards): each confirmed or coasting track's box (2 px when
// measured, 1 px when coasting), its id and method, and its path of foot
// points, in a colour of its id. No DDS.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <unordered_map>

#include <opencv2/core.hpp>

#include "panoptes/tracks2d.pb.h"

namespace panoptes {

class TrackOverlay {
 public:
  // Up to `max_path` foot points are kept per track (the tracker's
  // tracker.max_path; 0: no paths).
  explicit TrackOverlay(std::size_t max_path = 300) : max_path_(max_path) {}

  // Draws `tracks` on `bgr` (CV_8UC3) and extends each track's path by its
  // foot point. Call once per frame, in frame order: the paths are kept from
  // call to call, and a track that ended (DELETED) or was not reported for
  // a while is forgotten.
  void draw(cv::Mat& bgr, const msg::Tracks2D& tracks);

  std::size_t tracked() const { return paths_.size(); }

 private:
  struct Path {
    std::deque<cv::Point> points;
    std::uint64_t last_frame = 0;
  };
  std::size_t max_path_;
  std::uint64_t frame_ = 0;  // calls so far
  std::unordered_map<std::uint64_t, Path> paths_;
};

}  // namespace panoptes
