#include "panoptes/appearance/appearance.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace panoptes::appearance {
namespace {

using Histogram = std::array<double, kBins>;

// Value and saturation below these carry no reliable hue.
constexpr int kMinValue = 40, kMinSaturation = 20;
// A part with fewer counted pixels than this is not measured.
constexpr int kMinPixels = 24;

Histogram spreadOverHue(const std::vector<float>& h) {
  Histogram out{};
  for (int hue = 0; hue < kHueBins; ++hue)
    for (int sat = 0; sat < kSatBins; ++sat) {
      const double v = h[static_cast<std::size_t>(hue * kSatBins + sat)];
      const int before = (hue + kHueBins - 1) % kHueBins, after = (hue + 1) % kHueBins;
      out[static_cast<std::size_t>(hue * kSatBins + sat)] += v / 2;
      out[static_cast<std::size_t>(before * kSatBins + sat)] += v / 4;
      out[static_cast<std::size_t>(after * kSatBins + sat)] += v / 4;
    }
  return out;
}

double bhattacharyya(const std::vector<float>& a, const std::vector<float>& b) {
  const Histogram x = spreadOverHue(a), y = spreadOverHue(b);
  double sx = 0, sy = 0, bc = 0;
  for (std::size_t i = 0; i < kBins; ++i) {
    sx += x[i];
    sy += y[i];
    bc += std::sqrt(std::max(0.0, x[i]) * std::max(0.0, y[i]));
  }
  if (!(sx > 0) || !(sy > 0)) return 1;
  return std::sqrt(std::max(0.0, 1 - bc / std::sqrt(sx * sy)));
}

// One part's histogram into `out` (kBins, summing to 1); returns the pixels
// counted and sets `total` to the pixels looked at.
int partHistogram(const cv::Mat& hsv, const cv::Rect& r, const cv::Mat& fg, double fg_scale_x, double fg_scale_y,
                  std::vector<float>* out, int* total) {
  out->assign(kBins, 0.0f);
  int counted = 0;
  *total = r.area();
  for (int y = r.y; y < r.y + r.height; ++y) {
    const cv::Vec3b* row = hsv.ptr<cv::Vec3b>(y);
    const uchar* m = fg.empty() ? nullptr : fg.ptr<uchar>(std::min(fg.rows - 1, static_cast<int>(y * fg_scale_y)));
    for (int x = r.x; x < r.x + r.width; ++x) {
      if (m != nullptr && m[std::min(fg.cols - 1, static_cast<int>(x * fg_scale_x))] == 0) continue;
      const cv::Vec3b p = row[x];  // OpenCV 8-bit HSV: H 0..179, S and V 0..255
      if (p[2] < kMinValue || p[1] < kMinSaturation) continue;
      const int h = std::min(kHueBins - 1, p[0] * kHueBins / 180);
      const int s = std::min(kSatBins - 1, (p[1] - kMinSaturation) * kSatBins / (256 - kMinSaturation));
      (*out)[static_cast<std::size_t>(h * kSatBins + s)] += 1.0f;
      ++counted;
    }
  }
  if (counted > 0)
    for (float& v : *out) v /= static_cast<float>(counted);
  return counted;
}

}  // namespace

bool usable(const Appearance& a) { return a.weight > 0 && a.upper.size() == kBins && a.lower.size() == kBins; }

Appearance measure(const cv::Mat& bgr, const cv::Rect2d& box, const cv::Mat& foreground) {
  Appearance a;
  if (bgr.empty() || bgr.type() != CV_8UC3) return a;
  const cv::Rect frame(0, 0, bgr.cols, bgr.rows);
  auto part = [&](double top, double bottom) {
    const double w = box.width * 0.7;
    return cv::Rect(cv::Point(static_cast<int>(std::lround(box.x + (box.width - w) / 2)),
                              static_cast<int>(std::lround(box.y + top * box.height))),
                    cv::Point(static_cast<int>(std::lround(box.x + (box.width + w) / 2)),
                              static_cast<int>(std::lround(box.y + bottom * box.height))));
  };
  const cv::Rect upper = part(0.15, 0.5), lower = part(0.5, 0.9);
  const cv::Rect all = (upper | lower) & frame;
  if (all.area() < 2 * kMinPixels || (upper & frame).area() < upper.area() * 0.8 ||
      (lower & frame).area() < lower.area() * 0.8)
    return a;  // cut by the image's edge: not a whole look
  cv::Mat hsv;
  cv::cvtColor(bgr(all), hsv, cv::COLOR_BGR2HSV);
  const cv::Mat& fg = foreground;
  const double sx = fg.empty() ? 0 : static_cast<double>(fg.cols) / bgr.cols;
  const double sy = fg.empty() ? 0 : static_cast<double>(fg.rows) / bgr.rows;
  // Offsets into hsv (a copy of `all`); the mask is read in image pixels.
  cv::Mat fg_view;
  if (!fg.empty()) {
    // The mask's part under `all`, at the mask's own scale, read through
    // image coordinates relative to `all` below.
    const cv::Rect in_mask(static_cast<int>(all.x * sx), static_cast<int>(all.y * sy),
                           std::max(1, static_cast<int>(std::ceil(all.width * sx))),
                           std::max(1, static_cast<int>(std::ceil(all.height * sy))));
    fg_view = fg(in_mask & cv::Rect(0, 0, fg.cols, fg.rows));
  }
  int total_u = 0, total_l = 0;
  const cv::Rect ru = (upper & frame) - all.tl(), rl = (lower & frame) - all.tl();
  const int nu = partHistogram(hsv, ru, fg_view, sx, sy, &a.upper, &total_u);
  const int nl = partHistogram(hsv, rl, fg_view, sx, sy, &a.lower, &total_l);
  if (nu < kMinPixels || nl < kMinPixels) {
    a.upper.clear();
    a.lower.clear();
    return a;
  }
  a.weight = static_cast<float>(nu + nl) / static_cast<float>(std::max(1, total_u + total_l));
  return a;
}

std::optional<double> distance(const Appearance& a, const Appearance& b) {
  if (!usable(a) || !usable(b)) return std::nullopt;
  return (bhattacharyya(a.upper, b.upper) + bhattacharyya(a.lower, b.lower)) / 2;
}

void blend(Appearance* model, float* accumulated, const Appearance& seen, float window) {
  if (!usable(seen)) return;
  if (!usable(*model)) {
    *model = seen;
    *accumulated = seen.weight;
    return;
  }
  const float total = std::min(*accumulated + seen.weight, window);
  const float share = seen.weight / std::max(total, seen.weight);
  for (std::size_t i = 0; i < kBins; ++i) {
    model->upper[i] += share * (seen.upper[i] - model->upper[i]);
    model->lower[i] += share * (seen.lower[i] - model->lower[i]);
  }
  model->weight = std::max(model->weight, seen.weight);
  *accumulated = total;
}

}  // namespace panoptes::appearance
