// The still map of the console: area, zones, tripwires and each camera's
// ground field of view from its calibration (the one camera model,
// common/include/panoptes/geometry/camera_model.hpp).
#include <algorithm>
#include <cmath>
#include <numbers>

#include "panoptes/console/site_state.hpp"
#include "panoptes/geometry/camera_model.hpp"

namespace panoptes::console {

namespace {

constexpr int kEdgeSamples = 12;  // points per image edge

msg::Point3 point(double x, double y, double z = 0) {
  msg::Point3 p;
  p.set_x(x);
  p.set_y(y);
  p.set_z(z);
  return p;
}

// The image border cast on the ground, each point at most `range_m` from
// the camera (a ray at or above the horizon goes out that far, level).
std::vector<msg::Point3> groundFov(const geometry::CameraModel& m, double range_m) {
  const cv::Size size = m.imageSize();
  const double w = size.width > 0 ? size.width : 2 * m.K()(0, 2);
  const double h = size.height > 0 ? size.height : 2 * m.K()(1, 2);
  std::vector<cv::Point2d> border;
  for (int i = 0; i < kEdgeSamples; ++i) border.emplace_back(w * i / kEdgeSamples, h);             // bottom, left to right
  for (int i = 0; i < kEdgeSamples; ++i) border.emplace_back(w, h - h * i / kEdgeSamples);         // right, up
  for (int i = 0; i < kEdgeSamples; ++i) border.emplace_back(w - w * i / kEdgeSamples, 0);         // top, right to left
  for (int i = 0; i < kEdgeSamples; ++i) border.emplace_back(0, h * i / kEdgeSamples);             // left, down
  const cv::Vec3d c = m.center();
  std::vector<msg::Point3> out;
  for (const auto& px : border) {
    double x = 0, y = 0;
    const auto hit = m.groundHit(px);
    const double reach = hit ? std::hypot(hit->point.x - c[0], hit->point.y - c[1]) : 0;
    if (hit && reach <= range_m) {
      x = hit->point.x;
      y = hit->point.y;
    } else {
      const geometry::Ray r = m.ray(px);
      const double n = std::hypot(r.direction[0], r.direction[1]);
      if (n < 1e-9) continue;  // straight down or up: no direction on the ground
      x = c[0] + range_m * r.direction[0] / n;
      y = c[1] + range_m * r.direction[1] / n;
    }
    out.push_back(point(x, y));
  }
  return out;
}

}  // namespace

SiteMap siteMap(const config::Site& site, const std::filesystem::path& site_dir, std::vector<std::string>* problems) {
  SiteMap m;
  m.set_name(site.name());
  double x0 = site.area_min_x(), y0 = site.area_min_y(), x1 = site.area_max_x(), y1 = site.area_max_y();
  const bool has_area = x1 > x0 && y1 > y0;
  if (!has_area) {  // the zones' and tripwires' extent, else 10 m around the origin
    x0 = y0 = 1e300;
    x1 = y1 = -1e300;
    auto add = [&](double x, double y) {
      x0 = std::min(x0, x); y0 = std::min(y0, y);
      x1 = std::max(x1, x); y1 = std::max(y1, y);
    };
    for (const auto& z : site.zones())
      for (const auto& p : z.points()) add(p.x(), p.y());
    for (const auto& w : site.tripwires()) {
      add(w.a().x(), w.a().y());
      add(w.b().x(), w.b().y());
    }
    if (!(x1 > x0 && y1 > y0)) {
      x0 = y0 = -5;
      x1 = y1 = 5;
    }
  }
  m.set_min_x(x0);
  m.set_min_y(y0);
  m.set_max_x(x1);
  m.set_max_y(y1);
  const double range = 1.5 * std::hypot(x1 - x0, y1 - y0);
  for (const auto& c : site.cameras()) {
    if (!c.enabled()) continue;
    MapCamera& mc = *m.add_cameras();
    mc.set_id(c.id());
    if (!c.has_calibration()) continue;
    auto model = geometry::CameraModel::fromCalibration(c.id(), c.calibration(), site_dir);
    if (!model) {
      if (problems) problems->push_back("camera " + c.id() + ": " + model.error().str());
      continue;
    }
    const cv::Vec3d centre = model->center();
    *mc.mutable_position() = point(centre[0], centre[1], centre[2]);
    const cv::Vec3d axis = model->R().t() * cv::Vec3d(0, 0, 1);
    mc.set_heading_deg(std::atan2(axis[1], axis[0]) * 180.0 / std::numbers::pi);
    for (auto& p : groundFov(*model, range)) *mc.add_fov() = std::move(p);
  }
  for (const auto& z : site.zones()) {
    MapZone& mz = *m.add_zones();
    mz.set_id(z.id());
    mz.set_name(z.name());
    for (const auto& p : z.points()) *mz.add_points() = point(p.x(), p.y());
  }
  for (const auto& w : site.tripwires()) {
    MapTripwire& mw = *m.add_tripwires();
    mw.set_id(w.id());
    mw.set_name(w.name());
    *mw.mutable_a() = point(w.a().x(), w.a().y());
    *mw.mutable_b() = point(w.b().x(), w.b().y());
  }
  return m;
}

}  // namespace panoptes::console
