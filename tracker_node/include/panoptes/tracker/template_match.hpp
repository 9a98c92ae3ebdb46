#pragma once
// Template search: cv::matchTemplate in a window, over several scales, with
// the six OpenCV methods mapped onto one score scale.
//
// Score mapping. Whatever the method, the score of a match is the
// correlation coefficient (Pearson) of template T and image window I at
// the place the method chose, clamped to [0, 1]. Each raw value is an
// affine function of the cross term X = sum(T*I) once the sums and sums of
// squares of T and of the window are known (the window's come from the
// patch under the match), so it is inverted exactly:
//   SQDIFF         X = (T2 + I2 - r) / 2
//   SQDIFF_NORMED  X = (T2 + I2 - r * sqrt(T2 * I2)) / 2
//   CCORR          X = r
//   CCORR_NORMED   X = r * sqrt(T2 * I2)
//   CCOEFF         C = r                          (already centred)
//   CCOEFF_NORMED  score = r
// with C = X - sum_c(sumT_c * sumI_c) / n, score = C / sqrt(VT * VI),
// VT = T2 - sum_c(sumT_c^2) / n (per channel c, n pixels). So a threshold
// of 0.6 means "correlation 0.6 with the template" for every method; the
// methods differ in where they put the match: the minimum of the raw map
// for the squared differences, the maximum for the others (plain CCORR
// prefers bright places, as it always has). The mapping is monotone in the
// raw value (decreasing for SQDIFF*, increasing for the others). OpenCV
// saturates TM_SQDIFF_NORMED at 1; a saturated value scores 0.

#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "panoptes/tracker/track.hpp"

namespace panoptes::tracker {

bool isTemplateMethod(MatchMethod method);
int openCvMethod(MatchMethod method);  // cv::TM_*; requires isTemplateMethod

// Per-channel sums and the total sum of squares of a patch.
struct PatchStats {
  double pixels = 0;      // pixels per channel
  int channels = 1;
  cv::Scalar sum;         // per channel
  double sum_squares = 0; // all channels
};
PatchStats patchStats(const cv::Mat& patch);

// The raw value of `method` at one place to [0, 1] (see above).
double mapScore(MatchMethod method, double raw, const PatchStats& templ, const PatchStats& window);

// NCC (TM_CCOEFF_NORMED) of two patches, b resized to a's size; in [-1, 1].
double normalizedCorrelation(const cv::Mat& a, const cv::Mat& b);

struct Match {
  cv::Rect2d box;      // in image pixels
  double score = 0;    // mapped, [0, 1]
  double scale = 1;    // found size / searched size
};

struct SearchSettings {
  MatchMethod method = MatchMethod::kCcoeffNormed;
  int scale_levels = 1;         // levels each side of 1.0
  double scale_step = 1.2;      // multiplicative step between levels
  double max_template_area = 0; // px^2; larger templates are first matched at reduced resolution, then refined at full resolution around the peak (0: never)
  double scale_margin = 0;      // score another scale must gain over the searched size to win
};

// A track's appearance: the template it is searched with, and the anchor
// (the template when the track was confirmed) that guards against drift.
class TrackTemplate {
 public:
  // Replaces the template (the anchor stays).
  void reset(const cv::Mat& patch);
  // The current template becomes the anchor.
  void anchorHere() { templ_.copyTo(anchor_); }
  void setAnchor(const cv::Mat& anchor) { anchor.copyTo(anchor_); }
  // After a confident match: blends `patch` in with weight `blend` (1:
  // replace) unless NCC(anchor, patch) < 1 - max_drift. Returns whether the
  // template changed. The template takes the patch's size.
  bool update(const cv::Mat& patch, double max_drift, double blend);
  const cv::Mat& current() const { return templ_; }
  const cv::Mat& anchor() const { return anchor_; }
  bool empty() const { return templ_.empty(); }

 private:
  cv::Mat templ_;        // CV_8U, what is matched
  cv::Mat accumulator_;  // CV_32F, blended
  cv::Mat anchor_;
  cv::Mat scratch_, fresh_;
};

// Keeps the buffers of one track's searches so that repeated calls do not
// allocate (result maps, resized templates, the scaled window).
class TemplateSearch {
 public:
  // Looks for `templ` (CV_8U, 1 or 3 channels, same as image) at the sizes
  // size * step^k, k = -levels..levels, with its top-left corner anywhere
  // such that the box lies inside `window` (clipped to the image). Returns
  // the best scale's match, its scale refined between levels by a parabola
  // through the neighbouring scores. Empty when no size fits the window.
  std::optional<Match> search(const cv::Mat& image, const cv::Mat& templ, cv::Size2d size,
                              cv::Rect window, const SearchSettings& settings);

 private:
  cv::Mat window_scaled_;
  cv::Mat templ_scaled_, templ_full_, coarse_;
  std::vector<cv::Mat> results_;
};

}  // namespace panoptes::tracker
