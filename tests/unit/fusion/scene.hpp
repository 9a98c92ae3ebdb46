#pragma once
// Synthetic rigs and exact projections for the fusion tests.

#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "panoptes/fusion/camera_model.hpp"
#include "panoptes/fusion/types.hpp"

namespace panoptes::fusion::testing {

inline cv::Matx33d defaultK() { return {800, 0, 640, 0, 800, 360, 0, 0, 1}; }

// n cameras on a circle of radius 12 m around (0, 0), 5 m high, looking at
// the origin; 1280x720, optional distortion.
inline std::vector<CameraModel> ringRig(int n, std::vector<double> distortion = {}) {
  std::vector<CameraModel> rig;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * CV_PI * i / n + 0.3;
    auto cam = cameraLookingAt("cam" + std::to_string(i + 1), defaultK(), distortion,
                               {12 * std::cos(a), 12 * std::sin(a), 5}, {0, 0, 0}, {1280, 720});
    EXPECT_TRUE(cam.ok()) << cam.error();
    rig.push_back(*cam);
  }
  return rig;
}

// A walker of `height_m` standing at `ground` seen by `camera`: box from the
// foot and head projections (width 0.25 of the height), foot at the bottom
// centre. nullopt when the foot falls outside the image.
inline std::optional<Track2D> observe(const CameraModel& camera, const cv::Point2d& ground, std::uint64_t id,
                                      const cv::Point2d& velocity_m_s = {0, 0}, double height_m = 1.7) {
  const auto foot = camera.project({ground.x, ground.y, 0});
  const auto head = camera.project({ground.x, ground.y, height_m});
  if (!foot || !head) return std::nullopt;
  const cv::Size size = camera.imageSize();
  if (foot->x < 0 || foot->y < 0 || foot->x >= size.width || foot->y >= size.height) return std::nullopt;
  Track2D t;
  t.id = id;
  const double h = foot->y - head->y;
  t.box = {foot->x - 0.125 * h, head->y, 0.25 * h, h};
  t.foot = *foot;
  // Image velocity of the foot point by a finite difference over 10 ms.
  const double dt = 0.01;
  const auto later = camera.project({ground.x + velocity_m_s.x * dt, ground.y + velocity_m_s.y * dt, 0});
  if (later) t.velocity = (*later - *foot) / dt;
  t.state = TrackState::kConfirmed;
  return t;
}

inline constexpr Nanos kT0 = 1'700'000'000'000'000'000;  // an epoch-like start, ns

inline Nanos atSeconds(double s) { return kT0 + static_cast<Nanos>(std::llround(s * 1e9)); }

}  // namespace panoptes::fusion::testing
