#pragma once
// Dominant-colour model of one track: a hue histogram of its saturated
// pixels, searched by back-projection and CamShift.

#include <optional>

#include <opencv2/core/mat.hpp>

#include "panoptes/config/tracker.pb.h"
#include "panoptes/tracker/template_match.hpp"

namespace panoptes::tracker {

// Which pixels have a hue worth counting, and how finely it is counted.
struct ColorSettings {
  int bins = 0;               // hue_bins
  int min_saturation = 0;     // 0..255
  int min_value = 0;          // 0..255
  double min_share = 0;       // min_color_share: coloured share of a box for a dominant colour
  static ColorSettings from(const config::TrackerConfig& config);
};

class ColorModel {
 public:
  // Builds (or, with blend < 1, blends into) the histogram from `box` of the
  // BGR frame. False when too few pixels are saturated enough to say what
  // colour the target is (a grey target has no dominant colour).
  bool learn(const cv::Mat& bgr, const cv::Rect2d& box, const ColorSettings& settings, double blend);
  bool valid() const { return valid_; }

  // CamShift from `predicted` inside `window`. The score is the
  // Bhattacharyya similarity (1 - distance) of the model and the hue
  // histogram of the box found.
  std::optional<Match> search(const cv::Mat& bgr, const cv::Rect2d& predicted, cv::Rect window);

 private:
  bool histogram(const cv::Mat& bgr_roi, cv::Mat& hist);
  ColorSettings settings_;  // of the last learn
  bool valid_ = false;
  cv::Mat hist_, hsv_, mask_, backprojection_, scratch_hist_;
};

}  // namespace panoptes::tracker
