#pragma once
// Foreground detection: Gaussian blur, background subtraction (MOG2 or KNN) on a possibly downscaled
// image, threshold (drops shadows), opening and closing, connected
// components, and the rejection of regions that are not objects.

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "panoptes/config/tracker.pb.h"

namespace cv {
class BackgroundSubtractor;
}

namespace panoptes::tracker {
namespace detail {
class PersonSizeGrid;
}

// The image box one standing person whose foot is at `foot` (image pixels)
// would fill, from the camera's calibration; nullopt where it is unknown
// (off the ground, above the horizon).
using PersonSize = std::function<std::optional<cv::Size2d>(const cv::Point2d& foot)>;

// Limits on a connected component, in full-resolution pixels.
struct BlobLimits {
  double min_area = 0;    // pixels^2 (component pixels)
  double max_area = 0;
  double min_aspect = 0;  // height / width of its box
  double max_aspect = 0;
  double min_fill = 0;    // component pixels / box area
  // Height / width of one person. A blob less than split_aspect_share
  // times as tall for its width is people side by side: it is split into
  // equal columns, as many as persons of this shape fit its width (0:
  // never split).
  double person_aspect = 0;
  // With it, a blob at least split_person_widths expected widths of a
  // person at its foot wide is split by that width (each cut where the
  // mask is thinnest within split_slack of a part's width) instead of by
  // person_aspect; a blob shorter than hidden_feet_share of the expected
  // height is grown down to the ground.
  PersonSize person_size;
  double split_aspect_share = 0;   // ratio
  double split_person_widths = 0;  // person widths
  double split_slack = 0;          // share of a part's width
  double hidden_feet_share = 0;    // ratio
  // With person_size: a blob larger than one person (fit_trigger_width
  // widths or fit_trigger_height heights) is explained by person boxes
  // fitted to its mask instead (TrackerConfig fit_*).
  bool fit_persons = false;
  double fit_trigger_width = 0;   // person widths
  double fit_trigger_height = 0;  // person heights
  double fit_background_cost = 0;
  double fit_min_gain = 0;
  double fit_min_new = 0;
  int fit_max_persons = 0;
  static BlobLimits from(const config::TrackerConfig& config, PersonSize person_size = {});
};

struct Blob {
  cv::Rect2d box;     // full-resolution pixels
  double area = 0;    // component pixels, full resolution
  int component = 0;  // its connected component in the mask's labels (parts of one split blob share it)
};

// Components of a binary mask (non-zero = foreground) that pass the limits.
// `scale` is mask size / image size: boxes and areas are returned in image
// pixels. labels/stats/centroids are buffers kept by the caller.
// `grid`: limits.person_size sampled over the image (made here when null).
std::vector<Blob> findBlobs(const cv::Mat& mask, const BlobLimits& limits, double scale,
                            cv::Mat& labels, cv::Mat& stats, cv::Mat& centroids,
                            const detail::PersonSizeGrid* grid = nullptr);

// The background model's learning rate for a frame `interval_s` after the
// one before: `per_frame` (TrackerConfig.learning_rate, tuned at
// `tuned_fps` frames a second) applied for that time,
// 1 - (1 - per_frame)^(interval_s * tuned_fps), so that the model forgets
// at the same speed in seconds whatever the camera's frame rate, and a
// dropped frame's time is learnt too. The interval is capped at 1 s (after
// an outage the model learns one second's worth). `per_frame` < 0
// (automatic), tuned_fps <= 0 or interval_s <= 0: `per_frame` as given.
double learningRateFor(double per_frame, double interval_s, double tuned_fps);

class ForegroundDetector {
 public:
  explicit ForegroundDetector(const config::TrackerConfig& config, PersonSize person_size = {});
  ~ForegroundDetector();
  ForegroundDetector(ForegroundDetector&&) noexcept;
  ForegroundDetector& operator=(ForegroundDetector&&) noexcept;

  // `image`: the frame (gray or BGR), blurred here after downscaling.
  // Learns the background and returns the blobs; empty during the warm-up
  // frames. The frame is scaled to the background's overall brightness
  // first (the median ratio of the two), so a scene that darkens or
  // brightens as a whole is not foreground. `hold` (image pixels): where
  // tracked targets are. The background is not learnt there, so that a
  // person who stands still stays foreground (and leaves no ghost when they
  // go); there the foreground is the frame's difference from the background
  // model, beyond the model's own threshold on the frame's noise.
  // `interval_s`: the time since the frame before; after the warm-up the
  // model learns for that time (learningRateFor); 0: one frame's.
  std::vector<Blob> detect(const cv::Mat& image, const std::vector<cv::Rect2d>& hold = {}, double interval_s = 0);
  const cv::Mat& mask() const { return mask_; }
  // This frame's component `component` (Blob::component) explained by one
  // person box per seed (image pixels: where tracked people are
  // predicted), each kept within `reach_share` of a person's size of its
  // seed; nullopt where a seed's person shows no pixels of its own. Needs
  // a calibrated camera (all nullopt otherwise).
  std::vector<std::optional<cv::Rect2d>> refit(int component, const std::vector<cv::Rect2d>& seeds,
                                               double reach_share) const;
  double scale() const { return scale_; }

 private:
  config::TrackerConfig config_;
  BlobLimits limits_;
  double scale_ = 1;
  cv::Ptr<cv::BackgroundSubtractor> model_;
  cv::Mat small_, blurred_, raw_mask_, mask_, open_kernel_, close_kernel_, ignore_mask_;
  cv::Mat background_, composite_, compensated_, hold_mask_, difference_, reduced_;
  std::vector<cv::Rect> hold_rects_;               // this frame's held regions, mask pixels
  std::vector<float> ratios_, diffs_, backgrounds_;  // compareWithBackground()'s samples
  double min_variance_ = 4;  // the model's floor on a pixel's variance (grey levels^2)
  double gain_ = 1;          // this frame's brightness / the background's
  double sigma_ = 2;         // this frame's noise against the background, grey levels
  // gain_ and sigma_ of this frame (see detect()).
  void compareWithBackground(const cv::Mat& input);
  // Foreground of the held regions.
  void heldForeground(const cv::Mat& compensated);
  cv::Mat labels_, stats_, centroids_;
  std::shared_ptr<const detail::PersonSizeGrid> grid_;  // limits_.person_size sampled, made at the first frame
  long frames_ = 0;
};

}  // namespace panoptes::tracker
