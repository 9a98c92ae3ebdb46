#pragma once
// A person's look, as the tracker measures it and fusion compares it
// (panoptes.msg.Appearance in tracks2d.proto): hue-saturation histograms of
// the upper and the lower body, kHueBins x kSatBins each, hue outer (bin
// h * kSatBins + s), each summing to 1, with a weight 0..1 for how much of
// the body was seen (foreground) when it was measured.

#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "panoptes/appearance/bins.hpp"

namespace panoptes::appearance {

struct Appearance {
  std::vector<float> upper, lower;
  float weight = 0;
};

// Known and laid out as above (both parts kBins long, weight > 0).
bool usable(const Appearance& a);

// The look of the person in `box` of a BGR image: the upper body is 15-50 %
// of the box's height, the lower 50-90 % (head and feet left out), each the
// middle 70 % of its width. Only pixels where `foreground` (CV_8U, any
// size: it is scaled to the image) is set count; dark or grey pixels
// (value < 40 or saturation < 20) carry no reliable hue and are left out.
// Weight: the share of counted pixels among the regions' pixels. Not
// usable when the image's edge cuts the regions or too few pixels count.
Appearance measure(const cv::Mat& bgr, const cv::Rect2d& box, const cv::Mat& foreground = cv::Mat());

// How unlike two looks are, 0 (the same) .. 1 (nothing in common): the
// Bhattacharyya distance of each part, averaged over upper and lower body.
// Hue is circular and cameras differ a little in colour, so each histogram
// is first spread over its neighbouring hue bins (1/4, 1/2, 1/4). nullopt
// when either look is not usable.
std::optional<double> distance(const Appearance& a, const Appearance& b);

// A running look: observations' histograms averaged by their weights, the
// accumulated weight saturating at `window` (older looks fade as an
// exponential average of about that many observations).
void blend(Appearance* model, float* accumulated, const Appearance& seen, float window);

}  // namespace panoptes::appearance
