#include "panoptes/geometry/chessboard.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "panoptes/geometry/camera_model.hpp"

namespace panoptes::geometry {
namespace {

std::string boardName(const Chessboard& b) {
  return std::to_string(b.inner_corners.width) + "x" + std::to_string(b.inner_corners.height);
}

struct IntrinsicMats {
  cv::Mat K, D;
};

Expected<IntrinsicMats> mats(const config::Intrinsics& in) {
  auto K = intrinsicMatrix(in);
  if (!K) return Error{K.error().str()};
  IntrinsicMats m;
  m.K = cv::Mat(*K).clone();
  m.D = cv::Mat(1, in.distortion_size(), CV_64F);
  for (int i = 0; i < in.distortion_size(); ++i) m.D.at<double>(i) = in.distortion(i);
  return m;
}

}  // namespace

std::vector<cv::Point3f> Chessboard::objectPoints() const {
  std::vector<cv::Point3f> points;
  for (int r = 0; r < inner_corners.height; ++r)
    for (int c = 0; c < inner_corners.width; ++c)
      points.emplace_back(static_cast<float>(c * square_m), static_cast<float>(r * square_m), 0.f);
  return points;
}

Expected<Chessboard> parseChessboard(std::string_view corners, double square_m) {
  const std::string text(corners);
  const auto x = text.find('x');
  int w = 0, h = 0;
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    std::size_t used = 0;
    w = std::stoi(text.substr(0, x), &used);
    if (used != x) throw std::invalid_argument("trailing");
    const std::string rest = text.substr(x + 1);
    h = std::stoi(rest, &used);
    if (used != rest.size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    return Error{"board '" + text + "': expected inner corners as COLSxROWS, e.g. 9x6"};
  }
  if (w < 2 || h < 2) return Error{"board '" + text + "': at least 2x2 inner corners"};
  if (!(square_m > 0)) return Error{"square size must be > 0 metres"};
  return Chessboard{cv::Size(w, h), square_m};
}

Expected<std::vector<std::filesystem::path>> listImages(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return Error{dir.string() + ": not a folder"};
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff")
      files.push_back(entry.path());
  }
  if (ec) return Error{dir.string() + ": " + ec.message()};
  std::sort(files.begin(), files.end());
  if (files.empty()) return Error{dir.string() + ": no images (png, jpg, bmp, tif)"};
  return files;
}

Expected<std::vector<cv::Point2f>> findChessboard(const std::filesystem::path& image, const Chessboard& board,
                                                  cv::Size* image_size) {
  const cv::Mat gray = cv::imread(image.string(), cv::IMREAD_GRAYSCALE);
  if (gray.empty()) return Error{image.string() + ": cannot read the image"};
  if (image_size) *image_size = gray.size();
  std::vector<cv::Point2f> corners;
  const bool found = cv::findChessboardCorners(
      gray, board.inner_corners, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (!found) return Error{image.string() + ": chessboard " + boardName(board) + " not found"};
  // Search window: a third of the smallest corner spacing, so that it never
  // reaches the neighbouring corners, at most OpenCV's usual 11.
  double spacing = 1e9;
  for (std::size_t i = 1; i < corners.size(); ++i)
    if (i % static_cast<std::size_t>(board.inner_corners.width) != 0)
      spacing = std::min(spacing, static_cast<double>(cv::norm(corners[i] - corners[i - 1])));
  const int half = std::clamp(static_cast<int>(spacing / 3), 2, 11);
  cv::cornerSubPix(gray, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
  return corners;
}

config::Intrinsics IntrinsicsCalibration::intrinsics() const {
  config::Intrinsics in;
  in.set_fx(K(0, 0));
  in.set_fy(K(1, 1));
  in.set_cx(K(0, 2));
  in.set_cy(K(1, 2));
  for (double d : distortion) in.add_distortion(d);
  in.set_width(static_cast<unsigned>(image_size.width));
  in.set_height(static_cast<unsigned>(image_size.height));
  return in;
}

Expected<IntrinsicsCalibration> calibrateIntrinsics(const std::vector<std::filesystem::path>& images,
                                                    const Chessboard& board, bool allow_missing) {
  IntrinsicsCalibration result;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::string> used;
  std::string missing;
  for (const auto& file : images) {
    cv::Size size;
    auto corners = findChessboard(file, board, &size);
    if (!corners) {
      missing += (missing.empty() ? "" : "\n") + corners.error().str();
      result.skipped.push_back(file.string());
      continue;
    }
    if (result.image_size.area() == 0) result.image_size = size;
    if (size != result.image_size)
      return Error{file.string() + ": image size " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                   " differs from the first image's"};
    image_points.push_back(std::move(*corners));
    used.push_back(file.string());
  }
  if (!missing.empty() && !allow_missing) return Error{missing};
  if (image_points.size() < 3)
    return Error{"need at least 3 images showing the chessboard, got " + std::to_string(image_points.size()) +
                 (missing.empty() ? "" : ":\n" + missing)};
  const std::vector<std::vector<cv::Point3f>> object_points(image_points.size(), board.objectPoints());
  cv::Mat K, D, std_in, std_ex, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  result.rms_px = cv::calibrateCamera(object_points, image_points, result.image_size, K, D, rvecs, tvecs, std_in,
                                      std_ex, per_view);
  K.convertTo(K, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) result.K(r, c) = K.at<double>(r, c);
  D.convertTo(D, CV_64F);
  result.distortion.assign(D.begin<double>(), D.end<double>());
  for (std::size_t i = 0; i < used.size(); ++i)
    result.views.push_back({used[i], per_view.at<double>(static_cast<int>(i))});
  return result;
}

Expected<RelativePose> calibrateStereo(const std::vector<std::filesystem::path>& first,
                                       const std::vector<std::filesystem::path>& second, const Chessboard& board,
                                       const config::Intrinsics& first_intrinsics,
                                       const config::Intrinsics& second_intrinsics) {
  if (first.size() != second.size())
    return Error{"stereo: " + std::to_string(first.size()) + " images of the first camera but " +
                 std::to_string(second.size()) + " of the second; they are paired by sorted name"};
  auto m1 = mats(first_intrinsics);
  if (!m1) return Error{"first camera: " + m1.error().str()};
  auto m2 = mats(second_intrinsics);
  if (!m2) return Error{"second camera: " + m2.error().str()};
  std::vector<std::vector<cv::Point2f>> points1, points2;
  std::vector<std::string> names;
  std::string missing;
  cv::Size size;
  for (std::size_t i = 0; i < first.size(); ++i) {
    auto a = findChessboard(first[i], board, &size);
    auto b = findChessboard(second[i], board, nullptr);
    if (!a) missing += (missing.empty() ? "" : "\n") + a.error().str();
    if (!b) missing += (missing.empty() ? "" : "\n") + b.error().str();
    if (!a || !b) continue;
    points1.push_back(std::move(*a));
    points2.push_back(std::move(*b));
    names.push_back(first[i].string() + " | " + second[i].string());
  }
  if (!missing.empty()) return Error{missing};
  if (points1.empty()) return Error{"stereo: no image pairs"};
  const std::vector<std::vector<cv::Point3f>> object_points(points1.size(), board.objectPoints());
  cv::Mat R, T, E, F, per_view;
  RelativePose pose;
  pose.rms_px = cv::stereoCalibrate(object_points, points1, points2, m1->K, m1->D, m2->K, m2->D, size, R, T, E, F,
                                    per_view, cv::CALIB_FIX_INTRINSIC);
  R.convertTo(R, CV_64F);
  T.convertTo(T, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) pose.R(r, c) = R.at<double>(r, c);
  pose.t = {T.at<double>(0), T.at<double>(1), T.at<double>(2)};
  for (std::size_t i = 0; i < names.size(); ++i) {
    // Per view: one value per camera; report their RMS.
    const double e1 = per_view.at<double>(static_cast<int>(i), 0), e2 = per_view.at<double>(static_cast<int>(i), 1);
    pose.views.push_back({names[i], std::sqrt((e1 * e1 + e2 * e2) / 2)});
  }
  return pose;
}

Expected<std::vector<WorldPointPixel>> readWorldPoints(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return Error{file.string() + ": cannot open"};
  std::vector<WorldPointPixel> points;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    if (line.find_first_not_of(" \t\r,") == std::string::npos) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream fields(line);
    WorldPointPixel p;
    std::string extra;
    if (!(fields >> p.world.x >> p.world.y >> p.world.z >> p.pixel.x >> p.pixel.y) || (fields >> extra))
      return Error{file.string() + ":" + std::to_string(number) + ": expected 5 numbers 'X Y Z u v'"};
    points.push_back(p);
  }
  return points;
}

Expected<WorldPose> solveWorldPose(const std::vector<WorldPointPixel>& points, const config::Intrinsics& intrinsics) {
  if (points.size() < 4) return Error{"pnp: need at least 4 points, got " + std::to_string(points.size())};
  auto m = mats(intrinsics);
  if (!m) return Error{m.error().str()};
  std::vector<cv::Point3d> world;
  std::vector<cv::Point2d> pixels;
  for (const auto& p : points) {
    world.push_back(p.world);
    pixels.push_back(p.pixel);
  }
  // No single solver is right for every layout: the iterative one needs a
  // good start (its DLT start degenerates when nearly all points are on the
  // ground plane), EPnP is noisy with few points, SQPnP handles both but
  // is not always the most accurate. Each is refined with Levenberg-
  // Marquardt and the pose with the smallest reprojection error, all points
  // in front of the camera, wins.
  WorldPose pose;
  pose.rms_px = std::numeric_limits<double>::infinity();
  for (const int method : {cv::SOLVEPNP_SQPNP, cv::SOLVEPNP_ITERATIVE, cv::SOLVEPNP_EPNP}) {
    cv::Mat rvec, tvec;
    try {
      if (!cv::solvePnP(world, pixels, m->K, m->D, rvec, tvec, false, method)) continue;
      cv::solvePnPRefineLM(world, pixels, m->K, m->D, rvec, tvec);
    } catch (const cv::Exception&) {
      continue;  // a solver that refuses this point layout
    }
    cv::Mat Rm;
    cv::Rodrigues(rvec, Rm);
    cv::Matx33d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = Rm.at<double>(r, c);
    const cv::Vec3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
    bool in_front = true;
    for (const auto& w : world) in_front = in_front && (R * cv::Vec3d(w.x, w.y, w.z) + t)[2] > 0;
    if (!in_front) continue;
    std::vector<cv::Point2d> projected;
    cv::projectPoints(world, rvec, tvec, m->K, m->D, projected);
    std::vector<double> errors;
    double sum = 0;
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      errors.push_back(cv::norm(projected[i] - pixels[i]));
      sum += errors.back() * errors.back();
    }
    const double rms_px = std::sqrt(sum / static_cast<double>(pixels.size()));
    if (rms_px < pose.rms_px) {
      pose.R = R;
      pose.t = t;
      pose.rms_px = rms_px;
      pose.errors_px = std::move(errors);
    }
  }
  if (!std::isfinite(pose.rms_px))
    return Error{"pnp: no pose with every point in front of the camera (points collinear or mislabelled?)"};
  return pose;
}

config::Calibration calibrationSection(const config::Intrinsics& intrinsics, const cv::Matx33d* R, const cv::Vec3d* t) {
  config::Calibration c;
  *c.mutable_intrinsics() = intrinsics;
  if (R && t) {
    cv::Vec3d rvec;
    cv::Rodrigues(*R, rvec);
    auto* ex = c.mutable_extrinsics();
    for (int i = 0; i < 3; ++i) ex->add_rvec(rvec[i]);
    for (int i = 0; i < 3; ++i) ex->add_tvec((*t)[i]);
  }
  return c;
}

}  // namespace panoptes::geometry
