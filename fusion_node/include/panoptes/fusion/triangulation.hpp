#pragma once
// Triangulation from undistorted (normalized) image points of N cameras.

#include <optional>
#include <span>

#include <opencv2/core.hpp>

#include "panoptes/geometry/camera_model.hpp"

namespace panoptes::fusion {

// One camera's view of a point: the camera and the point in normalized
// undistorted coordinates (geometry::CameraModel::undistort).
struct PointView {
  const geometry::CameraModel* camera = nullptr;
  cv::Point2d normalized;
};

struct PointEstimate {
  cv::Point3d point;
  double rms_px = 0;  // RMS reprojection error, pixels (normalized error * focal)
};

// Linear N-view DLT (SVD of the 2N x 4 system), then Gauss-Newton on the
// reprojection error (a few iterations, stops when the step is below 1e-9 m).
// Needs >= 2 views; nullopt when the views are degenerate.
std::optional<PointEstimate> triangulatePoint(std::span<const PointView> views);

// A point on the ground plane z = 0 from N >= 1 views: starts at the
// information-weighted mean of the views' ground intersections, then
// minimises the reprojection error over (x, y) with z = 0 held (Gauss-
// Newton). With one view it is the ground intersection itself.
std::optional<PointEstimate> triangulateOnGround(std::span<const PointView> views);

// A point straight above `ground` (x, y fixed) seen by N >= 1 views: the
// height minimising the reprojection error (closed form, 1-D least squares).
std::optional<double> heightAbove(const cv::Point2d& ground, std::span<const PointView> views);

// A standing target as a vertical body: radius foot_radius_m at the ground
// and body_radius_m from half its height up to 0.85 of it (the torso). Its
// box's bottom centre is not the projection of its ground point: the bottom
// is the near edge of the feet and the centre follows the torso, which
// perspective shifts sideways.
struct BodyModel {
  double body_radius_m = 0;
  double foot_radius_m = 0;
  bool empty() const { return body_radius_m <= 0 && foot_radius_m <= 0; }
};

// Bottom centre of the box around the body standing at `ground`, minus the
// projection of `ground`, in normalized coordinates (12 points per ring;
// the box corners fall within ~1% of the radius of the exact silhouette).
// Zero when part of the body is behind the camera.
cv::Point2d footOffsetNormalized(const geometry::CameraModel& camera, const cv::Point2d& ground, double height_m,
                                 const BodyModel& body);

// The box of that body in pixels (distortion applied to the sampled points):
// what a perfect 2-D tracker reports. For tests and simulations.
std::optional<cv::Rect2d> bodyBox(const geometry::CameraModel& camera, const cv::Point2d& ground, double height_m,
                                  const BodyModel& body);

}  // namespace panoptes::fusion
