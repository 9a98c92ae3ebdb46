#pragma once
// Calibration from images (the panoptes_calibrate command): intrinsics from
// chessboard views, the relative pose of two cameras from chessboard pairs
// seen by both, and a camera's world pose from known world points and their
// pixels. Results convert to the config's Calibration section.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/config/calibration.pb.h"
#include "panoptes/common/expected.hpp"

namespace panoptes::geometry {

struct Chessboard {
  cv::Size inner_corners;  // corners per row x per column, "9x6"
  double square_m = 0;     // side of a square, metres
  std::vector<cv::Point3f> objectPoints() const;  // z = 0, row by row
};

// "9x6" and a square size > 0.
Expected<Chessboard> parseChessboard(std::string_view corners, double square_m);

// Image files of a folder with common image extensions, sorted by name.
Expected<std::vector<std::filesystem::path>> listImages(const std::filesystem::path& dir);

// Sub-pixel chessboard corners in one image. Errors name the image: "cannot
// read" or "chessboard 9x6 not found".
Expected<std::vector<cv::Point2f>> findChessboard(const std::filesystem::path& image, const Chessboard& board,
                                                  cv::Size* image_size);

struct ViewError {
  std::string image;
  double rms_px = 0;
};

struct IntrinsicsCalibration {
  cv::Matx33d K;
  std::vector<double> distortion;  // k1 k2 p1 p2 k3
  cv::Size image_size;
  double rms_px = 0;               // RMS reprojection error over all views
  std::vector<ViewError> views;
  std::vector<std::string> skipped;  // images without a board (allow_missing)
  config::Intrinsics intrinsics() const;
};

// cv::findChessboardCorners + cornerSubPix + calibrateCamera. Every image
// must show the board unless allow_missing (then they are listed in
// `skipped`); the error names each image in which it was not found. At
// least 3 views are needed.
Expected<IntrinsicsCalibration> calibrateIntrinsics(const std::vector<std::filesystem::path>& images,
                                                    const Chessboard& board, bool allow_missing = false);

struct RelativePose {
  cv::Matx33d R;   // X_second = R * X_first + t
  cv::Vec3d t;     // metres
  double rms_px = 0;
  std::vector<ViewError> views;  // "first | second" image names
};

// cv::stereoCalibrate with fixed intrinsics over image pairs (first[i],
// second[i]) that both show the board.
Expected<RelativePose> calibrateStereo(const std::vector<std::filesystem::path>& first,
                                       const std::vector<std::filesystem::path>& second, const Chessboard& board,
                                       const config::Intrinsics& first_intrinsics,
                                       const config::Intrinsics& second_intrinsics);

struct WorldPointPixel {
  cv::Point3d world;  // metres
  cv::Point2d pixel;
};

// Lines "X Y Z u v" (metres, pixels); '#' starts a comment. Errors name the
// file and line.
Expected<std::vector<WorldPointPixel>> readWorldPoints(const std::filesystem::path& file);

struct WorldPose {
  cv::Matx33d R;  // X_cam = R * X_world + t
  cv::Vec3d t;
  double rms_px = 0;
  std::vector<double> errors_px;  // per point
};

// cv::solvePnP (iterative, then Levenberg-Marquardt refinement); >= 4 points.
Expected<WorldPose> solveWorldPose(const std::vector<WorldPointPixel>& points, const config::Intrinsics& intrinsics);

// The Calibration section: intrinsics and, when given, extrinsics (rvec).
config::Calibration calibrationSection(const config::Intrinsics& intrinsics, const cv::Matx33d* R = nullptr,
                                       const cv::Vec3d* t = nullptr);

}  // namespace panoptes::geometry
