#pragma once
// Synthetic rigs and exact projections for the fusion tests.

#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "panoptes/config/fusion.pb.h"
#include "panoptes/geometry/camera_model.hpp"
#include "panoptes/fusion/triangulation.hpp"
#include "panoptes/fusion/types.hpp"

namespace panoptes::fusion::testing {

inline cv::Matx33d defaultK() { return {800, 0, 640, 0, 800, 360, 0, 0, 1}; }

// n cameras on a circle of radius 12 m around (0, 0), 5 m high, looking at
// the origin; 1280x720, optional distortion.
inline std::vector<geometry::CameraModel> ringRig(int n, std::vector<double> distortion = {}) {
  std::vector<geometry::CameraModel> rig;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * CV_PI * i / n + 0.3;
    auto cam = geometry::cameraLookingAt("cam" + std::to_string(i + 1), defaultK(), distortion,
                               {12 * std::cos(a), 12 * std::sin(a), 5}, {0, 0, 0}, {1280, 720});
    EXPECT_TRUE(cam.ok()) << cam.error().str();
    rig.push_back(*cam);
  }
  return rig;
}

// The body the fusion core assumes by default (fusion.proto body_radius_m,
// foot_radius_m): the test walkers have exactly that shape, so their boxes
// are what a perfect 2-D tracker reports.
inline BodyModel defaultBody() {
  const config::FusionConfig defaults;
  return {defaults.body_radius_m(), defaults.foot_radius_m()};
}

// A walker of `height_m` standing at `ground` seen by `camera`: the box of
// the body model, foot at its bottom centre, image velocity of the foot.
// nullopt when the box leaves the image.
inline std::optional<Track2D> observe(const geometry::CameraModel& camera, const cv::Point2d& ground, std::uint64_t id,
                                      const cv::Point2d& velocity_m_s = {0, 0}, double height_m = 1.7,
                                      const BodyModel& body = defaultBody()) {
  const auto box = bodyBox(camera, ground, height_m, body);
  if (!box) return std::nullopt;
  const cv::Size size = camera.imageSize();
  if (box->x < 0 || box->y < 0 || box->br().x >= size.width || box->br().y >= size.height) return std::nullopt;
  Track2D t;
  t.id = id;
  t.box = *box;
  t.foot = {box->x + box->width / 2, box->br().y};
  // Image velocity of the foot point by a finite difference over 10 ms.
  const double dt = 0.01;
  const cv::Point2d later_ground = ground + velocity_m_s * dt;
  if (const auto later = bodyBox(camera, later_ground, height_m, body))
    t.velocity = (cv::Point2d(later->x + later->width / 2, later->br().y) - t.foot) / dt;
  t.state = TrackState::kConfirmed;
  return t;
}

inline constexpr Nanos kT0 = 1'700'000'000'000'000'000;  // an epoch-like start, ns

inline Nanos atSeconds(double s) { return kT0 + static_cast<Nanos>(std::llround(s * 1e9)); }

}  // namespace panoptes::fusion::testing
