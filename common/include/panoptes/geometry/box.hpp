#pragma once
// Image boxes (pixels): the overlap measure every 2-D part of the project
// uses (tracker association, MOT evaluation).

#include <opencv2/core/types.hpp>

namespace panoptes::geometry {

// Intersection over union of two boxes; 0 when both are empty.
inline double iou(const cv::Rect2d& a, const cv::Rect2d& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace panoptes::geometry
