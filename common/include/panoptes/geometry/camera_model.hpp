#pragma once
// One calibrated camera (docs/architecture.md, Geometry): intrinsics K, OpenCV
// distortion, world-to-camera pose X_cam = R * X_world + t. World frame in
// metres, z up, ground plane z = 0.

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/config/calibration.pb.h"
#include "panoptes/common/expected.hpp"

namespace panoptes::geometry {

// A ray in the world frame: origin + s * direction, s >= 0, |direction| = 1.
struct Ray {
  cv::Vec3d origin;
  cv::Vec3d direction;
};

// Where a pixel's ray meets the ground, and how the ground point moves with
// the pixel: jacobian = d(ground x, y) / d(pixel u, v), metres per pixel.
struct GroundHit {
  cv::Point2d point;
  cv::Matx22d jacobian;
  double depth_m = 0;  // distance along the optical axis, metres
};

class CameraModel {
 public:
  // Checks the values: fx, fy > 0, 0/4/5/8/12/14 distortion coefficients,
  // R orthonormal with det +1. `id` names the camera in errors.
  static Expected<CameraModel> create(std::string id, const cv::Matx33d& K,
                                      std::vector<double> distortion, const cv::Matx33d& R,
                                      const cv::Vec3d& t, cv::Size image_size = {});
  // From the site config. `opencv_yaml` is resolved against `base_dir`.
  // Extrinsics are required (fusion needs the world pose).
  static Expected<CameraModel> fromCalibration(std::string id, const config::Calibration& calibration,
                                               const std::filesystem::path& base_dir = {});

  const std::string& id() const { return id_; }
  const cv::Matx33d& K() const { return K_; }
  const std::vector<double>& distortion() const { return distortion_; }
  const cv::Matx33d& R() const { return R_; }
  const cv::Vec3d& t() const { return t_; }
  cv::Vec3d center() const { return center_; }  // camera centre in the world, metres
  cv::Size imageSize() const { return image_size_; }
  // sqrt(fx * fy): pixels per unit of normalized image coordinates.
  double focalPx() const { return focal_px_; }

  // World point in camera coordinates (x right, y down, z forward, metres).
  cv::Vec3d toCamera(const cv::Point3d& world) const { return R_ * cv::Vec3d(world.x, world.y, world.z) + t_; }
  // World point to pixel, distortion applied; nullopt behind the camera.
  std::optional<cv::Point2d> project(const cv::Point3d& world) const;
  // World point to normalized undistorted coordinates (x/z, y/z).
  std::optional<cv::Point2d> projectNormalized(const cv::Point3d& world) const;
  // Pixels to normalized undistorted coordinates (cv::undistortPoints, run
  // to convergence rather than its default 5 iterations).
  void undistort(std::span<const cv::Point2d> pixels, std::span<cv::Point2d> normalized) const;
  cv::Point2d undistort(const cv::Point2d& pixel) const;
  // Normalized coordinates back to pixels (distortion applied).
  cv::Point2d distort(const cv::Point2d& normalized) const;

  Ray ray(const cv::Point2d& pixel) const;
  Ray rayNormalized(const cv::Point2d& normalized) const;
  // Intersection with z = 0; nullopt when the ray does not reach the ground
  // in front of the camera (at or above the horizon).
  std::optional<GroundHit> groundHit(const cv::Point2d& pixel) const;
  std::optional<GroundHit> groundHitNormalized(const cv::Point2d& normalized) const;

  // The calibration as config (intrinsics + extrinsics with rvec).
  config::Calibration toCalibration() const;

 private:
  std::string id_;
  cv::Matx33d K_;
  std::vector<double> distortion_;
  cv::Matx33d R_;
  cv::Vec3d t_;
  cv::Vec3d center_;
  cv::Size image_size_;
  double focal_px_ = 1;
};

// A camera at `eye` looking at `target` (world, metres) with the image x
// axis horizontal (z up): for synthetic rigs in tests and benchmarks.
Expected<CameraModel> cameraLookingAt(std::string id, const cv::Matx33d& K, std::vector<double> distortion,
                                      const cv::Vec3d& eye, const cv::Vec3d& target, cv::Size image_size);

// Intrinsics from the YAML written by OpenCV's calibration sample:
// camera_matrix (3x3), distortion_coefficients (1xN or Nx1, N in 0/4/5/8/
// 12/14), image_width, image_height (optional). Errors name the file and
// the key.
Expected<config::Intrinsics> readOpenCvIntrinsics(const std::filesystem::path& yaml);
// Writes the same format (so the OpenCV tools read it back).
Expected<bool> writeOpenCvIntrinsics(const std::filesystem::path& yaml, const config::Intrinsics& intrinsics);

// Rotation from Extrinsics: exactly one of rvec (3) or rotation (9,
// row-major); a matrix must be orthonormal with det +1 (tolerance 1e-6).
Expected<cv::Matx33d> rotationFromExtrinsics(const config::Extrinsics& extrinsics);
Expected<cv::Matx33d> intrinsicMatrix(const config::Intrinsics& intrinsics);

}  // namespace panoptes::geometry
