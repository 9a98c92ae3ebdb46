#include "color_model.hpp"

#include <algorithm>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace panoptes::tracker {
namespace {

cv::Rect inside(const cv::Rect2d& box, const cv::Mat& image) {
  return cv::Rect(box) & cv::Rect(0, 0, image.cols, image.rows);
}

}  // namespace

ColorSettings ColorSettings::from(const config::TrackerConfig& config) {
  return {config.hue_bins(), config.min_saturation(), config.min_value(), config.min_color_share()};
}

bool ColorModel::histogram(const cv::Mat& bgr_roi, cv::Mat& hist) {
  cv::cvtColor(bgr_roi, hsv_, cv::COLOR_BGR2HSV);
  cv::inRange(hsv_, cv::Scalar(0, settings_.min_saturation, settings_.min_value), cv::Scalar(180, 256, 256), mask_);
  const int coloured = cv::countNonZero(mask_);
  if (coloured < settings_.min_share * static_cast<double>(bgr_roi.total())) return false;
  const int channels[] = {0};
  const int sizes[] = {settings_.bins};
  const float range[] = {0, 180};
  const float* ranges[] = {range};
  cv::calcHist(&hsv_, 1, channels, mask_, hist, 1, sizes, ranges);
  cv::normalize(hist, hist, 0, 255, cv::NORM_MINMAX);
  return true;
}

bool ColorModel::learn(const cv::Mat& bgr, const cv::Rect2d& box, const ColorSettings& settings, double blend) {
  if (bgr.channels() != 3) return false;
  const cv::Rect r = inside(box, bgr);
  if (r.width < 2 || r.height < 2) return valid_;
  settings_ = settings;
  if (!histogram(bgr(r), scratch_hist_)) return valid_;
  if (!valid_ || blend >= 1.0 || hist_.empty()) {
    scratch_hist_.copyTo(hist_);
  } else {
    cv::addWeighted(hist_, 1.0 - blend, scratch_hist_, blend, 0.0, hist_);
    cv::normalize(hist_, hist_, 0, 255, cv::NORM_MINMAX);
  }
  valid_ = true;
  return true;
}

std::optional<Match> ColorModel::search(const cv::Mat& bgr, const cv::Rect2d& predicted, cv::Rect window) {
  if (!valid_ || bgr.channels() != 3) return std::nullopt;
  window &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (window.width < 4 || window.height < 4) return std::nullopt;
  cv::cvtColor(bgr(window), hsv_, cv::COLOR_BGR2HSV);
  const int channels[] = {0};
  const float range[] = {0, 180};
  const float* ranges[] = {range};
  cv::calcBackProject(&hsv_, 1, channels, hist_, backprojection_, ranges);
  cv::inRange(hsv_, cv::Scalar(0, settings_.min_saturation, settings_.min_value), cv::Scalar(180, 256, 256), mask_);
  backprojection_ &= mask_;
  cv::Rect start = cv::Rect(predicted - cv::Point2d(window.tl())) & cv::Rect(0, 0, window.width, window.height);
  if (start.width < 2 || start.height < 2) return std::nullopt;
  const cv::RotatedRect found =
      cv::CamShift(backprojection_, start, cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 10, 1));
  // CamShift's size follows the colour blob, which is smaller than the
  // target when it is not one colour all over, and it wanders: the centre
  // is taken, the size stays the prediction's (detections correct it).
  if (found.size.area() <= 0) return std::nullopt;
  const cv::Point2d centre(window.x + found.center.x, window.y + found.center.y);
  const double w = predicted.width, h = predicted.height;
  Match m;
  m.box = cv::Rect2d(centre.x - w / 2, centre.y - h / 2, w, h);
  const cv::Rect r = inside(m.box, bgr);
  if (r.width < 2 || r.height < 2) return std::nullopt;
  if (!histogram(bgr(r), scratch_hist_)) {
    m.score = 0;
    return m;
  }
  m.score = std::clamp(1.0 - cv::compareHist(hist_, scratch_hist_, cv::HISTCMP_BHATTACHARYYA), 0.0, 1.0);
  return m;
}

}  // namespace panoptes::tracker
