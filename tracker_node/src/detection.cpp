#include "panoptes/tracker/detection.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include "person_fit.hpp"

namespace panoptes::tracker {
namespace {

// Brightness changes of the whole frame within this share are left to the
// background model (its noise margin covers them).
constexpr double kGainTolerance = 0.02;
// The model's background image is read again every this many frames: it
// moves by the learning rate per frame (0.5 % by default), and reading it
// costs about a third of the model's own update.
constexpr long kBackgroundEvery = 5;
// The expected person size is sampled every this many image pixels.
constexpr int kGridStep = 8;

// Splits component `label` (box `b` in mask pixels) into `parts` columns,
// each cut moved to the thinnest column of the mask near its even place
// (within `slack` of a part's width); each part's box is then fitted to
// its own pixels.
void splitAtValleys(const cv::Mat& labels, int label, const cv::Rect& b, int parts, double slack, double to_image,
                    std::vector<Blob>& out) {
  std::vector<int> column(static_cast<std::size_t>(b.width), 0);
  for (int y = b.y; y < b.y + b.height; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = 0; x < b.width; ++x) column[static_cast<std::size_t>(x)] += row[b.x + x] == label;
  }
  std::vector<int> cuts = {0};
  const double part = static_cast<double>(b.width) / parts;
  for (int k = 1; k < parts; ++k) {
    const int centre = static_cast<int>(std::lround(k * part));
    const int reach = std::max(1, static_cast<int>(slack * part));
    int best = centre;
    for (int x = std::max(cuts.back() + 1, centre - reach); x <= std::min(b.width - 1, centre + reach); ++x) {
      if (column[static_cast<std::size_t>(x)] < column[static_cast<std::size_t>(best)]) best = x;
    }
    cuts.push_back(best);
  }
  cuts.push_back(b.width);
  for (int k = 0; k < parts; ++k) {
    int top = b.height, bottom = -1, pixels = 0;
    for (int y = 0; y < b.height; ++y) {
      const int* row = labels.ptr<int>(b.y + y);
      int n = 0;
      for (int x = cuts[static_cast<std::size_t>(k)]; x < cuts[static_cast<std::size_t>(k) + 1]; ++x) n += row[b.x + x] == label;
      if (n == 0) continue;
      top = std::min(top, y);
      bottom = y;
      pixels += n;
    }
    if (bottom < top) continue;
    const int x0 = b.x + cuts[static_cast<std::size_t>(k)], x1 = b.x + cuts[static_cast<std::size_t>(k) + 1];
    out.push_back({cv::Rect2d(x0 * to_image, (b.y + top) * to_image, (x1 - x0) * to_image, (bottom - top + 1) * to_image),
                   pixels * to_image * to_image, label});
  }
}

// A blob shorter than `share` of a person standing where its bottom is
// shows a person whose lower part is hidden (behind a wall, a bench,
// another person): its box is grown down to where a person whose head is
// at the blob's top would stand, so that the foot point is on the ground.
void extendHiddenFeet(Blob& b, const PersonSize& person_size, double share, double image_height) {
  const double top = b.box.y;
  double foot = b.box.y + b.box.height;
  const double cx = b.box.x + b.box.width / 2;
  const auto here = person_size({cx, foot});
  if (!here || b.box.height >= share * here->height) return;
  for (int k = 0; k < 4; ++k) {  // foot = top + height(foot), converges in a few steps
    const auto s = person_size({cx, foot});
    if (!s) return;
    foot = std::min(image_height, top + s->height);
  }
  if (foot > b.box.y + b.box.height) b.box.height = foot - b.box.y;
}

}  // namespace

BlobLimits BlobLimits::from(const config::TrackerConfig& config, PersonSize person_size) {
  return {config.min_area(),
          config.max_area(),
          config.min_aspect(),
          config.max_aspect(),
          config.min_fill(),
          config.person_aspect(),
          config.use_geometry() ? std::move(person_size) : PersonSize(),
          config.split_aspect_share(),
          config.split_person_widths(),
          config.split_slack(),
          config.hidden_feet_share(),
          config.fit_persons(),
          config.fit_trigger_width(),
          config.fit_trigger_height(),
          config.fit_background_cost(),
          config.fit_min_gain(),
          config.fit_min_new(),
          config.fit_max_persons()};
}

std::vector<Blob> findBlobs(const cv::Mat& mask, const BlobLimits& limits, double scale, cv::Mat& labels,
                            cv::Mat& stats, cv::Mat& centroids, const detail::PersonSizeGrid* grid) {
  std::vector<Blob> blobs;
  const int count = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  const double to_image = 1.0 / scale;
  std::optional<detail::PersonSizeGrid> own_grid;
  if (limits.person_size && limits.fit_persons && grid == nullptr) {
    own_grid.emplace(limits.person_size,
                     cv::Size(static_cast<int>(std::lround(mask.cols * to_image)), static_cast<int>(std::lround(mask.rows * to_image))),
                     kGridStep);
    grid = &*own_grid;
  }
  const auto fit = detail::FitSettings::from(limits);
  for (int i = 1; i < count; ++i) {  // 0 is the background
    const int* s = stats.ptr<int>(i);
    const double w = s[cv::CC_STAT_WIDTH], h = s[cv::CC_STAT_HEIGHT];
    const double pixels = s[cv::CC_STAT_AREA];
    const double area = pixels * to_image * to_image;
    const double aspect = h / w;
    const double fill = pixels / (w * h);
    if (area < limits.min_area || area > limits.max_area) continue;
    if (aspect < limits.min_aspect || aspect > limits.max_aspect) continue;
    if (fill < limits.min_fill) continue;
    const cv::Rect2d box(s[cv::CC_STAT_LEFT] * to_image, s[cv::CC_STAT_TOP] * to_image, w * to_image, h * to_image);
    // People side by side are split; not at the image border, where a
    // person coming in is cut to any width.
    const bool at_border = s[cv::CC_STAT_LEFT] == 0 || s[cv::CC_STAT_LEFT] + s[cv::CC_STAT_WIDTH] >= mask.cols;
    int parts = 1;
    if (limits.person_size) {
      const cv::Point2d foot(box.x + box.width / 2, box.y + box.height);
      const auto person = at_border ? std::nullopt : (grid != nullptr ? grid->at(foot) : limits.person_size(foot));
      // Larger than one person standing at its foot: the people in it.
      if (person && limits.fit_persons &&
          (box.width > limits.fit_trigger_width * person->width || box.height > limits.fit_trigger_height * person->height)) {
        const cv::Rect component(s[cv::CC_STAT_LEFT], s[cv::CC_STAT_TOP], s[cv::CC_STAT_WIDTH], s[cv::CC_STAT_HEIGHT]);
        const auto persons = detail::fitPersons(labels, i, component, *grid, scale, fit);
        if (persons.size() > 1) {
          for (const cv::Rect& r : persons) {
            const cv::Mat part = labels(r) == i;
            blobs.push_back({cv::Rect2d(r.x * to_image, r.y * to_image, r.width * to_image, r.height * to_image),
                             cv::countNonZero(part) * to_image * to_image, i});
          }
          continue;
        }
      }
      if (person && person->width > 0 && box.width >= limits.split_person_widths * person->width) {
        parts = std::max(1, static_cast<int>(std::lround(box.width / person->width)));
        while (parts > 1 && area / parts < limits.min_area) --parts;
      }
      if (parts > 1) {
        splitAtValleys(labels, i, cv::Rect(s[cv::CC_STAT_LEFT], s[cv::CC_STAT_TOP], s[cv::CC_STAT_WIDTH], s[cv::CC_STAT_HEIGHT]),
                       parts, limits.split_slack, to_image, blobs);
        continue;
      }
    } else if (limits.person_aspect > 0 && aspect < limits.split_aspect_share * limits.person_aspect && !at_border) {
      parts = std::max(1, static_cast<int>(std::lround(w * limits.person_aspect / h)));
      while (parts > 1 && area / parts < limits.min_area) --parts;
    }
    for (int k = 0; k < parts; ++k) {
      blobs.push_back({cv::Rect2d(box.x + box.width * k / parts, box.y, box.width / parts, box.height), area / parts, i});
    }
  }
  if (limits.person_size) {
    for (auto& b : blobs) extendHiddenFeet(b, limits.person_size, limits.hidden_feet_share, mask.rows * to_image);
  }
  return blobs;
}

ForegroundDetector::ForegroundDetector(const config::TrackerConfig& config, PersonSize person_size)
    : config_(config), limits_(BlobLimits::from(config, std::move(person_size))), scale_(config.detect_scale()) {
  if (config.background() == config::BG_KNN) {
    model_ = cv::createBackgroundSubtractorKNN(config.history(), config.var_threshold(), config.detect_shadows());
  } else {
    auto mog2 = cv::createBackgroundSubtractorMOG2(config.history(), config.var_threshold(), config.detect_shadows());
    min_variance_ = mog2->getVarMin();
    model_ = mog2;
  }
  // Kernels are sized in image pixels; the mask may be smaller. They stay
  // odd: an even kernel has no centre and shifts the mask by half a pixel
  // per operation (4 image pixels over open + close at half resolution).
  auto kernel = [&](int size) {
    const int k = 2 * static_cast<int>(std::floor(size * scale_ / 2)) + 1;
    return size > 0 && k > 1 ? cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)) : cv::Mat();
  };
  open_kernel_ = kernel(config.morph_open());
  close_kernel_ = kernel(config.morph_close());
}

ForegroundDetector::~ForegroundDetector() = default;
ForegroundDetector::ForegroundDetector(ForegroundDetector&&) noexcept = default;
ForegroundDetector& ForegroundDetector::operator=(ForegroundDetector&&) noexcept = default;

void ForegroundDetector::compareWithBackground(const cv::Mat& input) {
  // Every 4th row and column outside the held regions: the frame's
  // brightness against the background model's (the median ratio: the
  // people in view are few of these pixels), then the noise of the frame
  // so compensated (median absolute difference / 0.6745).
  ratios_.clear();
  diffs_.clear();
  const int channels = input.channels();
  for (int y = 0; y < input.rows; y += 4) {
    const uchar* in = input.ptr<uchar>(y);
    const uchar* bg = background_.ptr<uchar>(y);
    const uchar* h = hold_mask_.empty() ? nullptr : hold_mask_.ptr<uchar>(y);
    for (int x = 0; x < input.cols; x += 4) {
      if (h != nullptr && h[x] != 0) continue;
      for (int c = 0; c < channels; ++c) {
        const int i = x * channels + c;
        ratios_.push_back((in[i] + 1.0f) / (bg[i] + 1.0f));
        diffs_.push_back(static_cast<float>(in[i]));  // made differences below, once the gain is known
        backgrounds_.push_back(static_cast<float>(bg[i]));
      }
    }
  }
  if (ratios_.size() < 64) {  // nearly all held: keep the last estimates
    backgrounds_.clear();
    return;
  }
  auto median = [](std::vector<float>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return static_cast<double>(v[v.size() / 2]);
  };
  gain_ = median(ratios_);
  const float inverse = static_cast<float>(1.0 / gain_);
  for (std::size_t i = 0; i < diffs_.size(); ++i) diffs_[i] = std::abs(diffs_[i] * inverse - backgrounds_[i]);
  backgrounds_.clear();
  // Not below the model's own floor on a pixel's variance (MOG2's varMin).
  sigma_ = std::max(std::sqrt(min_variance_), median(diffs_) / 0.6745);
}

void ForegroundDetector::heldForeground(const cv::Mat& compensated) {
  // MOG2 and KNN call a pixel foreground beyond sqrt(var_threshold) sigmas;
  // only inside the held rectangles (the model's mask stands elsewhere).
  const double threshold = std::sqrt(config_.var_threshold()) * sigma_;
  for (const cv::Rect& r : hold_rects_) {
    cv::absdiff(compensated(r), background_(r), difference_);
    if (compensated.channels() > 1) {
      cv::Mat per_channel = difference_.reshape(1, r.width * r.height);
      cv::reduce(per_channel, reduced_, 1, cv::REDUCE_MAX);
      difference_ = reduced_.reshape(1, r.height);
    }
    cv::threshold(difference_, raw_mask_(r), threshold, 255, cv::THRESH_BINARY);
  }
}

double learningRateFor(double per_frame, double interval_s, double tuned_fps) {
  if (per_frame < 0 || !(tuned_fps > 0) || !(interval_s > 0)) return per_frame;
  if (per_frame >= 1) return 1;
  const double frames = std::min(interval_s, 1.0) * tuned_fps;
  return 1.0 - std::pow(1.0 - per_frame, frames);
}

std::vector<Blob> ForegroundDetector::detect(const cv::Mat& image, const std::vector<cv::Rect2d>& hold,
                                             double interval_s) {
  // Downscale first (area averaging), then blur at the small size with the
  // kernel scaled alike: the same smoothing for a quarter of the work.
  const cv::Mat* input = &image;
  if (scale_ != 1.0) {
    cv::resize(image, small_, cv::Size(), scale_, scale_, cv::INTER_AREA);
    input = &small_;
  }
  const int k = 2 * static_cast<int>(std::floor(config_.blur_kernel() * scale_ / 2)) + 1;
  if (k > 1) {
    cv::GaussianBlur(*input, blurred_, cv::Size(k, k), config_.blur_sigma() * scale_);
    input = &blurred_;
  } else if (scale_ == 1.0 && config_.blur_kernel() > 1) {
    cv::GaussianBlur(*input, blurred_, cv::Size(config_.blur_kernel(), config_.blur_kernel()), config_.blur_sigma());
    input = &blurred_;
  }
  // During the warm-up the model learns at its automatic rate (1/frames),
  // so that it settles fast; then at the configured one.
  if (frames_ < config_.warmup_frames()) {
    model_->apply(*input, raw_mask_, -1.0);
  } else {
    // Held regions: where targets are tracked (see detect()).
    hold_mask_.create(input->size(), CV_8U);
    hold_mask_.setTo(0);
    hold_rects_.clear();
    const cv::Rect frame(0, 0, input->cols, input->rows);
    for (const auto& b : hold) {
      const cv::Rect r = cv::Rect(cv::Point(static_cast<int>(std::floor(b.x * scale_)), static_cast<int>(std::floor(b.y * scale_))),
                                  cv::Point(static_cast<int>(std::ceil((b.x + b.width) * scale_)),
                                            static_cast<int>(std::ceil((b.y + b.height) * scale_)))) &
                         frame;
      if (r.empty()) continue;
      hold_mask_(r).setTo(255);
      hold_rects_.push_back(r);
    }
    // The model sees the frame at the background's brightness: a scene
    // that darkens or brightens as a whole (clouds, lights) is not all
    // foreground while the model learns it.
    if (background_.empty() || (frames_ - config_.warmup_frames()) % kBackgroundEvery == 0)
      model_->getBackgroundImage(background_);
    compareWithBackground(*input);
    const double rate = learningRateFor(config_.learning_rate(), interval_s, config_.tuned_fps());
    if (config_.compensate_brightness() && std::abs(gain_ - 1.0) > kGainTolerance) {
      input->convertTo(compensated_, -1, 1.0 / gain_, 0);
      input = &compensated_;
    }
    if (hold.empty()) {
      model_->apply(*input, raw_mask_, rate);
    } else {
      // The background goes in where targets are tracked, so the model does
      // not learn them; there the foreground is the difference from it.
      input->copyTo(composite_);
      for (const cv::Rect& r : hold_rects_) background_(r).copyTo(composite_(r));
      model_->apply(composite_, raw_mask_, rate);
      heldForeground(*input);
    }
  }
  // Shadows are marked 127 by both models: the threshold drops them.
  cv::threshold(raw_mask_, mask_, config_.foreground_threshold() - 1, 255, cv::THRESH_BINARY);
  if (config_.ignore_size() > 0) {
    if (ignore_mask_.size() != mask_.size()) {
      ignore_mask_ = cv::Mat(mask_.size(), CV_8U, cv::Scalar(255));
      for (const auto& r : config_.ignore()) {
        cv::Rect box(static_cast<int>(r.x() * scale_), static_cast<int>(r.y() * scale_),
                     static_cast<int>(std::ceil(r.w() * scale_)), static_cast<int>(std::ceil(r.h() * scale_)));
        ignore_mask_(box & cv::Rect(0, 0, mask_.cols, mask_.rows)).setTo(0);
      }
    }
    cv::bitwise_and(mask_, ignore_mask_, mask_);
  }
  if (!open_kernel_.empty()) cv::morphologyEx(mask_, mask_, cv::MORPH_OPEN, open_kernel_);
  if (!close_kernel_.empty()) cv::morphologyEx(mask_, mask_, cv::MORPH_CLOSE, close_kernel_);
  ++frames_;
  if (frames_ <= config_.warmup_frames()) return {};
  if (limits_.person_size && limits_.fit_persons && (!grid_ || grid_->image() != image.size())) {
    grid_ = std::make_shared<const detail::PersonSizeGrid>(limits_.person_size, image.size(), kGridStep);
  }
  return findBlobs(mask_, limits_, scale_, labels_, stats_, centroids_, grid_.get());
}

std::vector<std::optional<cv::Rect2d>> ForegroundDetector::refit(int component, const std::vector<cv::Rect2d>& seeds,
                                                                double reach_share) const {
  std::vector<std::optional<cv::Rect2d>> out(seeds.size());
  if (!grid_ || component <= 0 || component >= stats_.rows || labels_.empty()) return out;
  const int* s = stats_.ptr<int>(component);
  const cv::Rect box(s[cv::CC_STAT_LEFT], s[cv::CC_STAT_TOP], s[cv::CC_STAT_WIDTH], s[cv::CC_STAT_HEIGHT]);
  std::vector<cv::Rect> in_mask;
  for (const cv::Rect2d& b : seeds) {
    in_mask.emplace_back(static_cast<int>(std::lround(b.x * scale_)), static_cast<int>(std::lround(b.y * scale_)),
                         std::max(1, static_cast<int>(std::lround(b.width * scale_))),
                         std::max(1, static_cast<int>(std::lround(b.height * scale_))));
  }
  const auto boxes = detail::fitSeeded(labels_, component, box, *grid_, scale_, detail::FitSettings::from(limits_), in_mask,
                                       reach_share);
  const double to_image = 1.0 / scale_;
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    if (!boxes[i]) continue;
    const cv::Rect& r = *boxes[i];
    Blob b{cv::Rect2d(r.x * to_image, r.y * to_image, r.width * to_image, r.height * to_image), 0, component};
    extendHiddenFeet(b, limits_.person_size, limits_.hidden_feet_share, labels_.rows * to_image);
    out[i] = b.box;
  }
  return out;
}

}  // namespace panoptes::tracker
