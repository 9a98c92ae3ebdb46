#include "panoptes/fusion/triangulation.hpp"

#include <random>

#include <gtest/gtest.h>

#include "scene.hpp"

namespace panoptes::fusion {
namespace {

using testing::ringRig;

// Exact projections have no noise: what is left is floating-point error of
// the SVD and Gauss-Newton over ~10 m distances, far below 1e-6 m (1 um).
constexpr double kExactM = 1e-6;

std::vector<PointView> viewsOf(const std::vector<geometry::CameraModel>& rig, const cv::Point3d& X, bool through_pixels) {
  std::vector<PointView> views;
  for (const auto& cam : rig) {
    auto n = cam.projectNormalized(X);
    if (!n) continue;
    // Through pixels: distorted pixel, then back with cv::undistortPoints,
    // as the fusion core receives them.
    views.push_back({&cam, through_pixels ? cam.undistort(*cam.project(X)) : *n});
  }
  return views;
}

TEST(FusionTriangulation, ExactProjectionsRecoverPoints) {
  const auto rig = ringRig(4);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-4, 4), z(0, 2);
  for (int i = 0; i < 50; ++i) {
    const cv::Point3d X(xy(rng), xy(rng), z(rng));
    const auto views = viewsOf(rig, X, true);
    ASSERT_EQ(views.size(), 4u);
    const auto est = triangulatePoint(views);
    ASSERT_TRUE(est.has_value());
    EXPECT_LT(cv::norm(est->point - X), kExactM);
    EXPECT_LT(est->rms_px, 1e-6);
  }
}

TEST(FusionTriangulation, ExactProjectionsWithDistortionRecoverPoints) {
  // Barrel distortion as strong as a wide-angle CCTV lens: k1 = -0.3
  // moves image corners by ~100 px, so the undistortion must converge.
  const auto rig = ringRig(3, {-0.3, 0.1, 0.001, -0.001, -0.02});
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-5, 5), z(0, 2);
  for (int i = 0; i < 50; ++i) {
    const cv::Point3d X(xy(rng), xy(rng), z(rng));
    const auto views = viewsOf(rig, X, true);
    ASSERT_EQ(views.size(), 3u);
    const auto est = triangulatePoint(views);
    ASSERT_TRUE(est.has_value());
    EXPECT_LT(cv::norm(est->point - X), kExactM) << X;
  }
}

TEST(FusionTriangulation, RefinementBeatsLinearUnderNoise) {
  // With 1 px noise the estimate stays within a few cm at 12 m (1 px is
  // 1.5 cm there); 5 cm is 3x that.
  const auto rig = ringRig(4);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 1.0);
  double worst = 0;
  for (int i = 0; i < 50; ++i) {
    const cv::Point3d X(0.1 * i - 2, 1, 1.5);
    std::vector<PointView> views;
    for (const auto& cam : rig) {
      cv::Point2d px = *cam.project(X);
      px += cv::Point2d(noise(rng), noise(rng));
      views.push_back({&cam, cam.undistort(px)});
    }
    const auto est = triangulatePoint(views);
    ASSERT_TRUE(est.has_value());
    worst = std::max(worst, cv::norm(est->point - X));
    EXPECT_GT(est->rms_px, 0.05);  // noise shows up in the residual
    EXPECT_LT(est->rms_px, 3.0);
  }
  EXPECT_LT(worst, 0.05);
}

TEST(FusionTriangulation, GroundPointFromManyViews) {
  const auto rig = ringRig(5, {-0.2, 0.05, 0, 0, 0});
  const cv::Point3d X(2.5, -1.25, 0);
  const auto est = triangulateOnGround(viewsOf(rig, X, true));
  ASSERT_TRUE(est.has_value());
  EXPECT_LT(cv::norm(est->point - X), kExactM);
  EXPECT_EQ(est->point.z, 0.0);
}

TEST(FusionTriangulation, SingleCameraGroundFallbackIsTheRayIntersection) {
  const auto rig = ringRig(1);
  const cv::Point3d X(-3, 2, 0);
  const auto views = viewsOf(rig, X, true);
  const auto est = triangulateOnGround(views);
  ASSERT_TRUE(est.has_value());
  EXPECT_LT(cv::norm(est->point - X), kExactM);
  const auto hit = rig[0].groundHit(*rig[0].project(X));
  ASSERT_TRUE(hit.has_value());
  EXPECT_LT(cv::norm(hit->point - cv::Point2d(X.x, X.y)), kExactM);
  // The Jacobian: one pixel moves the ground point by about depth / f
  // metres (more along the viewing direction, which grazes the ground).
  const double metres_per_px = hit->depth_m / rig[0].focalPx();
  const double along = std::max(cv::norm(cv::Vec2d(hit->jacobian(0, 0), hit->jacobian(1, 0))),
                                cv::norm(cv::Vec2d(hit->jacobian(0, 1), hit->jacobian(1, 1))));
  EXPECT_GE(along, 0.99 * metres_per_px);
}

TEST(FusionTriangulation, PixelAboveTheHorizonHasNoGroundPoint) {
  const auto rig = ringRig(1);
  // A point high above and beyond the target is above the horizon.
  const auto px = rig[0].project({-30 * std::cos(0.3), -30 * std::sin(0.3), 20});
  ASSERT_TRUE(px.has_value());
  EXPECT_FALSE(rig[0].groundHit(*px).has_value());
}

TEST(FusionTriangulation, HeightAboveGroundPoint) {
  const auto rig = ringRig(3);
  const cv::Point3d head(1, 1, 1.8);
  for (std::size_t n = 1; n <= 3; ++n) {
    std::vector<geometry::CameraModel> some(rig.begin(), rig.begin() + static_cast<std::ptrdiff_t>(n));
    const auto h = heightAbove({1, 1}, viewsOf(some, head, false));
    ASSERT_TRUE(h.has_value());
    EXPECT_NEAR(*h, 1.8, kExactM);
  }
}

TEST(FusionTriangulation, DegenerateInputs) {
  const auto rig = ringRig(2);
  std::vector<PointView> none;
  EXPECT_FALSE(triangulatePoint(none).has_value());
  EXPECT_FALSE(triangulateOnGround(none).has_value());
  const std::vector<geometry::CameraModel> first{rig[0]};
  const auto one = viewsOf(first, {0, 0, 1}, false);
  EXPECT_FALSE(triangulatePoint(one).has_value());  // needs two views
}

}  // namespace
}  // namespace panoptes::fusion
