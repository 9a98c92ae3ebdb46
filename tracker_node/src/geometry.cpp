#include "panoptes/tracker/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace panoptes::tracker {

PersonSize personSizeFrom(const geometry::CameraModel& camera, double height_m, double width_m) {
  return [camera, height_m, width_m](const cv::Point2d& foot) -> std::optional<cv::Size2d> {
    const auto hit = camera.groundHit(foot);
    if (!hit) return std::nullopt;
    const cv::Point3d p(hit->point.x, hit->point.y, 0.0);
    const cv::Vec3d c = camera.center();
    cv::Vec2d across(-(p.y - c[1]), p.x - c[0]);  // on the ground, across the view
    const double n = std::hypot(across[0], across[1]);
    if (n <= 0) return std::nullopt;
    across *= width_m / 2 / n;
    // The box around the person's outline at foot, waist and head height:
    // a person seen tilted (lens distortion, a rolled camera) is wider.
    double x0 = foot.x, x1 = foot.x, y0 = foot.y, y1 = foot.y;
    for (const double z : {0.0, height_m / 2, height_m}) {
      for (const double side : {-1.0, 1.0}) {
        const auto q = camera.project({p.x + side * across[0], p.y + side * across[1], z});
        if (!q) return std::nullopt;
        x0 = std::min(x0, q->x), x1 = std::max(x1, q->x);
        y0 = std::min(y0, q->y), y1 = std::max(y1, q->y);
      }
    }
    const double w = x1 - x0, h = y1 - y0;
    if (!(h > 0) || !(w > 0)) return std::nullopt;
    return cv::Size2d(w, h);
  };
}

}  // namespace panoptes::tracker
