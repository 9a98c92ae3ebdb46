#pragma once
// Explaining a blob by the people in it: boxes of the size the camera's
// calibration gives at each foot pixel, fitted to the blob's mask
// (detection.cpp uses it for blobs larger than one person).

#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "panoptes/tracker/detection.hpp"

namespace panoptes::tracker::detail {

// The expected size of a person at every foot pixel, sampled every `step`
// image pixels and looked up at the nearest sample: the calibration's
// projection is too slow to call for each candidate box.
class PersonSizeGrid {
 public:
  PersonSizeGrid(const PersonSize& size, cv::Size image, int step);
  // Image pixels in, image pixels out.
  std::optional<cv::Size2d> at(const cv::Point2d& foot) const;
  cv::Size image() const { return image_; }

 private:
  cv::Size image_;
  int step_ = 8, cols_ = 0, rows_ = 0;
  std::vector<cv::Size2f> sizes_;  // 0 x 0 where unknown
};

struct FitSettings {
  double background_cost = 0.5;  // per background pixel a box takes in, against 1 per foreground pixel
  double min_gain = 0.3;         // share of its uncovered part a box must gain
  double min_new = 0.15;         // share of its area in new foreground a box needs
  int max_persons = 6;
  static FitSettings from(const BlobLimits& limits) {
    return {limits.fit_background_cost, limits.fit_min_gain, limits.fit_min_new, limits.fit_max_persons};
  }
};

// The person boxes (mask pixels, each fitted to the component's pixels
// inside it) that explain component `label` of `labels` inside `box` (mask
// pixels). `scale`: mask size / image size. At least one box when the
// calibration knows a size there; empty otherwise.
std::vector<cv::Rect> fitPersons(const cv::Mat& labels, int label, const cv::Rect& box, const PersonSizeGrid& grid,
                                 double scale, const FitSettings& settings);

// The same component explained by one box per seed (blob-global mask
// pixels: where tracked people are predicted), each moved to its best
// place with its foot within `reach_share` of a person's width across and
// height down from its seed's, the others fixed; nullopt for a seed whose
// box does not gain enough (fit_min_new, fit_min_gain: a person hidden,
// or gone).
std::vector<std::optional<cv::Rect>> fitSeeded(const cv::Mat& labels, int label, const cv::Rect& box,
                                               const PersonSizeGrid& grid, double scale, const FitSettings& settings,
                                               const std::vector<cv::Rect>& seeds, double reach_share);

}  // namespace panoptes::tracker::detail
