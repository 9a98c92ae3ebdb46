#include "panoptes/tracker/template_match.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace panoptes::tracker {

bool isTemplateMethod(MatchMethod method) {
  return static_cast<int>(method) >= static_cast<int>(MatchMethod::kSqdiff) &&
         static_cast<int>(method) <= static_cast<int>(MatchMethod::kCcoeffNormed);
}

int openCvMethod(MatchMethod method) {
  switch (method) {
    case MatchMethod::kSqdiff: return cv::TM_SQDIFF;
    case MatchMethod::kSqdiffNormed: return cv::TM_SQDIFF_NORMED;
    case MatchMethod::kCcorr: return cv::TM_CCORR;
    case MatchMethod::kCcorrNormed: return cv::TM_CCORR_NORMED;
    case MatchMethod::kCcoeff: return cv::TM_CCOEFF;
    default: return cv::TM_CCOEFF_NORMED;
  }
}

PatchStats patchStats(const cv::Mat& patch) {
  PatchStats s;
  s.pixels = static_cast<double>(patch.total());
  s.channels = patch.channels();
  s.sum = cv::sum(patch);
  s.sum_squares = patch.dot(patch);
  return s;
}

double mapScore(MatchMethod method, double raw, const PatchStats& templ, const PatchStats& window) {
  if (method == MatchMethod::kCcoeffNormed) return std::clamp(raw, 0.0, 1.0);
  // OpenCV saturates TM_SQDIFF_NORMED at 1 (where the squared difference
  // exceeds sqrt(T2 * I2), i.e. the patches are at best weakly alike): the
  // true value is unknown there, so it scores 0.
  if (method == MatchMethod::kSqdiffNormed && raw >= 1.0) return 0.0;
  const double n = templ.pixels;
  double cross_means = 0, var_t = templ.sum_squares, var_i = window.sum_squares;
  for (int c = 0; c < templ.channels; ++c) {
    cross_means += templ.sum[c] * window.sum[c] / n;
    var_t -= templ.sum[c] * templ.sum[c] / n;
    var_i -= window.sum[c] * window.sum[c] / n;
  }
  // A flat template or window correlates with nothing.
  if (var_t <= 1e-6 * n || var_i <= 1e-6 * n) return 0.0;
  const double t2 = templ.sum_squares, i2 = window.sum_squares;
  double covariance = 0;
  switch (method) {
    case MatchMethod::kSqdiff: covariance = (t2 + i2 - raw) / 2 - cross_means; break;
    case MatchMethod::kSqdiffNormed: covariance = (t2 + i2 - raw * std::sqrt(t2 * i2)) / 2 - cross_means; break;
    case MatchMethod::kCcorr: covariance = raw - cross_means; break;
    case MatchMethod::kCcorrNormed: covariance = raw * std::sqrt(t2 * i2) - cross_means; break;
    case MatchMethod::kCcoeff: covariance = raw; break;
    default: return 0.0;
  }
  return std::clamp(covariance / std::sqrt(var_t * var_i), 0.0, 1.0);
}

double normalizedCorrelation(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return -1;
  cv::Mat resized;
  const cv::Mat* other = &b;
  if (b.size() != a.size()) {
    cv::resize(b, resized, a.size(), 0, 0, cv::INTER_AREA);
    other = &resized;
  }
  cv::Mat out;
  cv::matchTemplate(a, *other, out, cv::TM_CCOEFF_NORMED);
  return static_cast<double>(out.at<float>(0, 0));
}

void TrackTemplate::reset(const cv::Mat& patch) {
  if (patch.empty()) return;
  patch.copyTo(templ_);
  patch.convertTo(accumulator_, CV_32F);
}

bool TrackTemplate::update(const cv::Mat& patch, double max_drift, double blend) {
  if (patch.empty()) return false;
  if (!anchor_.empty() && normalizedCorrelation(anchor_, patch) < 1.0 - max_drift) return false;
  if (blend >= 1.0 || accumulator_.empty() || accumulator_.type() != CV_MAKETYPE(CV_32F, patch.channels())) {
    reset(patch);
    return true;
  }
  if (accumulator_.size() != patch.size()) {
    cv::resize(accumulator_, scratch_, patch.size(), 0, 0, cv::INTER_LINEAR);
    std::swap(scratch_, accumulator_);
  }
  patch.convertTo(fresh_, CV_32F);
  cv::addWeighted(accumulator_, 1.0 - blend, fresh_, blend, 0.0, accumulator_);
  accumulator_.convertTo(templ_, CV_8U);
  return true;
}

namespace {

// Sub-pixel offset of a peak from the values either side (parabola).
double peakOffset(double left, double centre, double right) {
  const double curvature = left - 2 * centre + right;
  if (std::abs(curvature) < 1e-12) return 0.0;
  return std::clamp(0.5 * (left - right) / curvature, -0.5, 0.5);
}

}  // namespace

std::optional<Match> TemplateSearch::search(const cv::Mat& image, const cv::Mat& templ, cv::Size2d size,
                                            cv::Rect window, const SearchSettings& settings) {
  window &= cv::Rect(0, 0, image.cols, image.rows);
  if (templ.empty() || window.width < 4 || window.height < 4 || size.width < 2 || size.height < 2) {
    return std::nullopt;
  }
  const int levels = std::max(0, settings.scale_levels);
  // Resolution at which to match: big templates are matched smaller.
  double f = 1.0;
  if (settings.max_template_area > 0 && size.area() > settings.max_template_area) {
    f = std::sqrt(settings.max_template_area / size.area());
  }
  const cv::Mat roi = image(window);
  if (f < 1.0) cv::resize(roi, window_scaled_, cv::Size(), f, f, cv::INTER_AREA);
  const int method = openCvMethod(settings.method);
  const bool minimum = method == cv::TM_SQDIFF || method == cv::TM_SQDIFF_NORMED;
  auto peak = [&](const cv::Mat& result) {
    double lo = 0, hi = 0;
    cv::Point lo_at, hi_at;
    cv::minMaxLoc(result, &lo, &hi, &lo_at, &hi_at);
    return std::make_pair(minimum ? lo_at : hi_at, minimum ? lo : hi);
  };

  const int count = 2 * levels + 1;
  results_.resize(static_cast<std::size_t>(count));
  std::vector<double> scores(count, -1.0);
  std::vector<Match> matches(count);
  for (int k = -levels; k <= levels; ++k) {
    const double s = std::pow(settings.scale_step, k);
    const int tw = static_cast<int>(std::lround(size.width * s));
    const int th = static_cast<int>(std::lround(size.height * s));
    if (tw < 2 || th < 2 || tw > roi.cols || th > roi.rows) continue;
    const cv::Mat* t = &templ;
    if (templ.cols != tw || templ.rows != th) {
      cv::resize(templ, templ_full_, cv::Size(tw, th), 0, 0,
                 tw * th < templ.cols * templ.rows ? cv::INTER_AREA : cv::INTER_LINEAR);
      t = &templ_full_;
    }
    cv::Rect fine(0, 0, roi.cols, roi.rows);  // where the full-resolution match runs
    if (f < 1.0) {
      // Coarse: at reduced resolution over the whole window. Fine: at full
      // resolution a pixel or two around the coarse peak, so that place and
      // score do not depend on how the target sits on the coarse grid.
      const int cw = std::max(2, static_cast<int>(std::lround(tw * f)));
      const int ch = std::max(2, static_cast<int>(std::lround(th * f)));
      if (cw > window_scaled_.cols || ch > window_scaled_.rows) continue;
      cv::resize(templ, templ_scaled_, cv::Size(cw, ch), 0, 0, cv::INTER_AREA);
      cv::matchTemplate(window_scaled_, templ_scaled_, coarse_, method);
      const cv::Point c = peak(coarse_).first;
      const int r = static_cast<int>(std::ceil(1.0 / f)) + 1;
      fine = cv::Rect(static_cast<int>(c.x / f) - r, static_cast<int>(c.y / f) - r, tw + 2 * r, th + 2 * r) & fine;
      if (fine.width < tw || fine.height < th) continue;
    }
    cv::Mat& result = results_[static_cast<std::size_t>(k + levels)];
    cv::matchTemplate(roi(fine), *t, result, method);
    const auto [at, raw] = peak(result);
    const double score = mapScore(settings.method, raw, patchStats(*t), patchStats(roi(cv::Rect(fine.tl() + at, t->size()))));
    // Sub-pixel peak on the raw map (sign does not matter for the offset).
    double dx = 0, dy = 0;
    if (at.x > 0 && at.x + 1 < result.cols) {
      dx = peakOffset(result.at<float>(at.y, at.x - 1), result.at<float>(at.y, at.x), result.at<float>(at.y, at.x + 1));
    }
    if (at.y > 0 && at.y + 1 < result.rows) {
      dy = peakOffset(result.at<float>(at.y - 1, at.x), result.at<float>(at.y, at.x), result.at<float>(at.y + 1, at.x));
    }
    Match& m = matches[static_cast<std::size_t>(k + levels)];
    m.box = cv::Rect2d(window.x + fine.x + at.x + dx, window.y + fine.y + at.y + dy, tw, th);
    m.score = score;
    m.scale = s;
    scores[static_cast<std::size_t>(k + levels)] = score;
  }
  const auto best_it = std::max_element(scores.begin(), scores.end());
  if (*best_it < 0) return std::nullopt;
  int best = static_cast<int>(best_it - scores.begin());
  // Smaller templates correlate better by chance: another size must win
  // by a margin.
  if (best != levels && scores[levels] >= 0 && scores[best] < scores[levels] + settings.scale_margin) best = levels;
  Match found = matches[static_cast<std::size_t>(best)];
  // The scale between levels, from a parabola in log-scale through the
  // three scores, only when another level than the searched size won: at
  // the searched size the neighbours' scores are lopsided by the same small
  // template bias, and refining there would shrink every box a little each
  // frame.
  if (best != levels && best > 0 && best + 1 < count && scores[best - 1] >= 0 && scores[best + 1] >= 0) {
    const double offset = peakOffset(scores[best - 1], scores[best], scores[best + 1]);
    const double refined = found.scale * std::pow(settings.scale_step, offset);
    const cv::Point2d centre(found.box.x + found.box.width / 2, found.box.y + found.box.height / 2);
    found.scale = refined;
    found.box = cv::Rect2d(centre.x - size.width * refined / 2, centre.y - size.height * refined / 2,
                           size.width * refined, size.height * refined);
  }
  return found;
}

}  // namespace panoptes::tracker
