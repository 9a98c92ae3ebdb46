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
  const cv::Mat* area = &roi;
  if (f < 1.0) {
    cv::resize(roi, window_scaled_, cv::Size(), f, f, cv::INTER_AREA);
    area = &window_scaled_;
  }
  const int method = openCvMethod(settings.method);
  const bool minimum = method == cv::TM_SQDIFF || method == cv::TM_SQDIFF_NORMED;

  const int count = 2 * levels + 1;
  results_.resize(static_cast<std::size_t>(count));
  std::vector<double> scores(count, -1.0);
  std::vector<Match> matches(count);
  for (int k = -levels; k <= levels; ++k) {
    const double s = std::pow(settings.scale_step, k);
    const int tw = static_cast<int>(std::lround(size.width * s * f));
    const int th = static_cast<int>(std::lround(size.height * s * f));
    if (tw < 2 || th < 2 || tw > area->cols || th > area->rows) continue;
    const cv::Mat* t = &templ;
    if (templ.cols != tw || templ.rows != th) {
      cv::resize(templ, templ_scaled_, cv::Size(tw, th), 0, 0, tw * th < templ.cols * templ.rows ? cv::INTER_AREA : cv::INTER_LINEAR);
      t = &templ_scaled_;
    }
    cv::Mat& result = results_[static_cast<std::size_t>(k + levels)];
    cv::matchTemplate(*area, *t, result, method);
    double lo = 0, hi = 0;
    cv::Point lo_at, hi_at;
    cv::minMaxLoc(result, &lo, &hi, &lo_at, &hi_at);
    const cv::Point at = minimum ? lo_at : hi_at;
    const double raw = minimum ? lo : hi;
    const double score = mapScore(settings.method, raw, patchStats(*t),
                                  patchStats((*area)(cv::Rect(at.x, at.y, tw, th))));
    // Sub-pixel peak on the raw map (sign does not matter for the offset).
    double dx = 0, dy = 0;
    if (at.x > 0 && at.x + 1 < result.cols) {
      dx = peakOffset(result.at<float>(at.y, at.x - 1), result.at<float>(at.y, at.x), result.at<float>(at.y, at.x + 1));
    }
    if (at.y > 0 && at.y + 1 < result.rows) {
      dy = peakOffset(result.at<float>(at.y - 1, at.x), result.at<float>(at.y, at.x), result.at<float>(at.y + 1, at.x));
    }
    Match& m = matches[static_cast<std::size_t>(k + levels)];
    m.box = cv::Rect2d(window.x + (at.x + dx) / f, window.y + (at.y + dy) / f, tw / f, th / f);
    m.score = score;
    m.scale = s;
    scores[static_cast<std::size_t>(k + levels)] = score;
  }
  const auto best_it = std::max_element(scores.begin(), scores.end());
  if (*best_it < 0) return std::nullopt;
  const int best = static_cast<int>(best_it - scores.begin());
  Match found = matches[static_cast<std::size_t>(best)];
  if (best > 0 && best + 1 < count && scores[best - 1] >= 0 && scores[best + 1] >= 0) {
    // Scale between levels: parabola in log-scale through the three scores.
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
