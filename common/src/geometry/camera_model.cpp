#include "panoptes/geometry/camera_model.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <opencv2/calib3d.hpp>

namespace panoptes::geometry {
namespace {

constexpr double kOrthonormalTolerance = 1e-6;

bool validDistortionCount(std::size_t n) { return n == 0 || n == 4 || n == 5 || n == 8 || n == 12; }

std::string shape(const cv::Mat& m) {
  std::ostringstream s;
  s << m.rows << "x" << m.cols;
  return s.str();
}

Expected<cv::Matx33d> checkRotation(const cv::Matx33d& R, const std::string& what) {
  const cv::Matx33d should_be_identity = R * R.t();
  const double off = cv::norm(should_be_identity - cv::Matx33d::eye(), cv::NORM_INF);
  if (!(off < kOrthonormalTolerance)) {
    std::ostringstream s;
    s << what << ": rotation is not orthonormal (max |R*R^T - I| = " << off << ", tolerance "
      << kOrthonormalTolerance << ")";
    return Error{s.str()};
  }
  if (cv::determinant(R) < 0) return Error{what + ": rotation has determinant -1 (a reflection)"};
  return R;
}

}  // namespace

Expected<cv::Matx33d> intrinsicMatrix(const config::Intrinsics& in) {
  if (!in.has_fx() || !in.has_fy() || !in.has_cx() || !in.has_cy())
    return Error{"intrinsics: fx, fy, cx and cy are required"};
  if (!(in.fx() > 0) || !(in.fy() > 0)) return Error{"intrinsics: fx and fy must be > 0"};
  return cv::Matx33d(in.fx(), 0, in.cx(), 0, in.fy(), in.cy(), 0, 0, 1);
}

Expected<cv::Matx33d> rotationFromExtrinsics(const config::Extrinsics& ex) {
  const bool has_rvec = ex.rvec_size() > 0;
  const bool has_matrix = ex.rotation_size() > 0;
  if (has_rvec == has_matrix) return Error{"extrinsics: give exactly one of rvec (3 values) or rotation (9 values)"};
  if (has_rvec) {
    if (ex.rvec_size() != 3)
      return Error{"extrinsics.rvec: expected 3 values, got " + std::to_string(ex.rvec_size())};
    cv::Matx33d R;
    cv::Rodrigues(cv::Vec3d(ex.rvec(0), ex.rvec(1), ex.rvec(2)), R);
    return R;
  }
  if (ex.rotation_size() != 9)
    return Error{"extrinsics.rotation: expected 9 values (3x3 row-major), got " +
                 std::to_string(ex.rotation_size())};
  cv::Matx33d R;
  for (int i = 0; i < 9; ++i) R.val[i] = ex.rotation(i);
  return checkRotation(R, "extrinsics.rotation");
}

Expected<CameraModel> CameraModel::create(std::string id, const cv::Matx33d& K, std::vector<double> distortion,
                                          const cv::Matx33d& R, const cv::Vec3d& t, cv::Size image_size) {
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0)) return Error{id + ": fx and fy must be > 0"};
  if (!validDistortionCount(distortion.size()))
    return Error{id + ": distortion must have 0, 4, 5, 8 or 12 coefficients, got " +
                 std::to_string(distortion.size())};
  auto rotation = checkRotation(R, id);
  if (!rotation) return Error{rotation.error().str()};
  CameraModel m;
  m.id_ = std::move(id);
  m.K_ = K;
  if (std::all_of(distortion.begin(), distortion.end(), [](double d) { return d == 0.0; })) distortion.clear();
  m.distortion_ = std::move(distortion);
  m.R_ = R;
  m.t_ = t;
  m.center_ = -(R.t() * t);
  m.image_size_ = image_size;
  m.focal_px_ = std::sqrt(K(0, 0) * K(1, 1));
  return m;
}

Expected<CameraModel> CameraModel::fromCalibration(std::string id, const config::Calibration& c,
                                                   const std::filesystem::path& base_dir) {
  config::Intrinsics intrinsics;
  if (c.has_intrinsics() && c.has_opencv_yaml())
    return Error{id + ": calibration: give intrinsics or opencv_yaml, not both"};
  if (c.has_opencv_yaml()) {
    std::filesystem::path file = c.opencv_yaml();
    if (file.is_relative() && !base_dir.empty()) file = base_dir / file;
    auto read = readOpenCvIntrinsics(file);
    if (!read) return Error{id + ": " + read.error().str()};
    intrinsics = *read;
  } else if (c.has_intrinsics()) {
    intrinsics = c.intrinsics();
  } else {
    return Error{id + ": calibration: no intrinsics and no opencv_yaml"};
  }
  auto K = intrinsicMatrix(intrinsics);
  if (!K) return Error{id + ": " + K.error().str()};
  if (!c.has_extrinsics()) return Error{id + ": calibration: no extrinsics (fusion needs the camera's world pose)"};
  auto R = rotationFromExtrinsics(c.extrinsics());
  if (!R) return Error{id + ": " + R.error().str()};
  if (c.extrinsics().tvec_size() != 3)
    return Error{id + ": extrinsics.tvec: expected 3 values, got " + std::to_string(c.extrinsics().tvec_size())};
  const cv::Vec3d t(c.extrinsics().tvec(0), c.extrinsics().tvec(1), c.extrinsics().tvec(2));
  std::vector<double> dist(intrinsics.distortion().begin(), intrinsics.distortion().end());
  return create(std::move(id), *K, std::move(dist), *R, t,
                cv::Size(static_cast<int>(intrinsics.width()), static_cast<int>(intrinsics.height())));
}

cv::Point2d CameraModel::distort(const cv::Point2d& n) const {
  double x = n.x, y = n.y;
  if (!distortion_.empty()) {
    const auto k = [this](std::size_t i) { return i < distortion_.size() ? distortion_[i] : 0.0; };
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double radial = (1 + k(0) * r2 + k(1) * r4 + k(4) * r6) / (1 + k(5) * r2 + k(6) * r4 + k(7) * r6);
    const double xd = x * radial + 2 * k(2) * x * y + k(3) * (r2 + 2 * x * x) + k(8) * r2 + k(9) * r4;
    const double yd = y * radial + k(2) * (r2 + 2 * y * y) + 2 * k(3) * x * y + k(10) * r2 + k(11) * r4;
    x = xd;
    y = yd;
  }
  return {K_(0, 0) * x + K_(0, 1) * y + K_(0, 2), K_(1, 1) * y + K_(1, 2)};
}

std::optional<cv::Point2d> CameraModel::projectNormalized(const cv::Point3d& w) const {
  const cv::Vec3d c = toCamera(w);
  if (!(c[2] > 1e-9)) return std::nullopt;
  return cv::Point2d(c[0] / c[2], c[1] / c[2]);
}

std::optional<cv::Point2d> CameraModel::project(const cv::Point3d& w) const {
  auto n = projectNormalized(w);
  if (!n) return std::nullopt;
  return distort(*n);
}

void CameraModel::undistort(std::span<const cv::Point2d> pixels, std::span<cv::Point2d> normalized) const {
  const std::size_t n = std::min(pixels.size(), normalized.size());
  if (n == 0) return;
  if (distortion_.empty()) {
    const double fx = K_(0, 0), fy = K_(1, 1), cx = K_(0, 2), cy = K_(1, 2), s = K_(0, 1);
    for (std::size_t i = 0; i < n; ++i) {
      const double y = (pixels[i].y - cy) / fy;
      normalized[i] = {(pixels[i].x - cx - s * y) / fx, y};
    }
    return;
  }
  const cv::Mat src(static_cast<int>(n), 1, CV_64FC2, const_cast<cv::Point2d*>(pixels.data()));
  cv::Mat dst(static_cast<int>(n), 1, CV_64FC2, normalized.data());
  // cv::undistortPoints' fixed-point iteration converges linearly: its
  // default 5 iterations leave 1e-3 px and more at the corners of a strongly
  // distorted image, and reaching 1e-9 takes it ~100. So: 10 of its
  // iterations, then Newton steps on the same model, which converge
  // quadratically (two or three steps to 1e-12).
  cv::undistortPoints(src, dst, K_, distortion_, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 10, 0));
  const double fx = K_(0, 0), fy = K_(1, 1);
  constexpr double kH = 1e-7;  // finite-difference step, normalized units
  for (std::size_t i = 0; i < n; ++i) {
    cv::Point2d x = normalized[i];
    for (int it = 0; it < 4; ++it) {
      const cv::Point2d p = distort(x);
      const cv::Point2d r((p.x - pixels[i].x) / fx, (p.y - pixels[i].y) / fy);
      if (std::abs(r.x) + std::abs(r.y) < 1e-14) break;
      const cv::Point2d dx = (distort({x.x + kH, x.y}) - p) / kH;
      const cv::Point2d dy = (distort({x.x, x.y + kH}) - p) / kH;
      const cv::Matx22d J(dx.x / fx, dy.x / fx, dx.y / fy, dy.y / fy);
      const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
      if (!(std::abs(det) > 1e-12)) break;
      x.x -= (J(1, 1) * r.x - J(0, 1) * r.y) / det;
      x.y -= (-J(1, 0) * r.x + J(0, 0) * r.y) / det;
    }
    normalized[i] = x;
  }
}

cv::Point2d CameraModel::undistort(const cv::Point2d& pixel) const {
  cv::Point2d out;
  undistort(std::span<const cv::Point2d>(&pixel, 1), std::span<cv::Point2d>(&out, 1));
  return out;
}

Ray CameraModel::rayNormalized(const cv::Point2d& n) const {
  const cv::Vec3d d = R_.t() * cv::Vec3d(n.x, n.y, 1.0);
  return {center_, d / cv::norm(d)};
}

Ray CameraModel::ray(const cv::Point2d& pixel) const { return rayNormalized(undistort(pixel)); }

std::optional<GroundHit> CameraModel::groundHitNormalized(const cv::Point2d& n) const {
  // X = C + s * d with d = R^T (x, y, 1); s = -C.z / d.z.
  const cv::Matx33d Rt = R_.t();
  const cv::Vec3d d = Rt * cv::Vec3d(n.x, n.y, 1.0);
  const cv::Vec3d& C = center_;
  if (!(std::abs(d[2]) > 1e-12)) return std::nullopt;
  const double s = -C[2] / d[2];
  if (!(s > 0)) return std::nullopt;
  GroundHit hit;
  hit.point = {C[0] + s * d[0], C[1] + s * d[1]};
  hit.depth_m = s;  // d has unit z in camera coordinates, so s is the depth
  // dX/dx_k = s * (r_k - d * r_k.z / d.z), r_k = column k of R^T; then
  // d(normalized)/d(pixel) = diag(1/fx, 1/fy) (distortion's slope ignored).
  for (int k = 0; k < 2; ++k) {
    const cv::Vec3d r(Rt(0, k), Rt(1, k), Rt(2, k));
    const cv::Vec3d dX = s * (r - d * (r[2] / d[2]));
    const double per_px = 1.0 / K_(k, k);
    hit.jacobian(0, k) = dX[0] * per_px;
    hit.jacobian(1, k) = dX[1] * per_px;
  }
  return hit;
}

std::optional<GroundHit> CameraModel::groundHit(const cv::Point2d& pixel) const {
  return groundHitNormalized(undistort(pixel));
}

Expected<CameraModel> cameraLookingAt(std::string id, const cv::Matx33d& K, std::vector<double> distortion,
                                      const cv::Vec3d& eye, const cv::Vec3d& target, cv::Size image_size) {
  const cv::Vec3d z = cv::normalize(target - eye);
  const cv::Vec3d side = z.cross(cv::Vec3d(0, 0, 1));
  if (!(cv::norm(side) > 1e-9)) return Error{id + ": looking straight up or down, the image x axis is undefined"};
  const cv::Vec3d x = cv::normalize(side);
  const cv::Vec3d y = z.cross(x);  // image y points down
  const cv::Matx33d R(x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]);
  return CameraModel::create(std::move(id), K, std::move(distortion), R, -(R * eye), image_size);
}

config::Calibration CameraModel::toCalibration() const {
  config::Calibration c;
  auto* in = c.mutable_intrinsics();
  in->set_fx(K_(0, 0));
  in->set_fy(K_(1, 1));
  in->set_cx(K_(0, 2));
  in->set_cy(K_(1, 2));
  for (double d : distortion_) in->add_distortion(d);
  if (image_size_.width > 0) in->set_width(static_cast<unsigned>(image_size_.width));
  if (image_size_.height > 0) in->set_height(static_cast<unsigned>(image_size_.height));
  cv::Vec3d rvec;
  cv::Rodrigues(R_, rvec);
  auto* ex = c.mutable_extrinsics();
  for (int i = 0; i < 3; ++i) ex->add_rvec(rvec[i]);
  for (int i = 0; i < 3; ++i) ex->add_tvec(t_[i]);
  return c;
}

Expected<config::Intrinsics> readOpenCvIntrinsics(const std::filesystem::path& yaml) {
  const std::string name = yaml.string();
  cv::FileStorage fs;
  try {
    if (!fs.open(name, cv::FileStorage::READ)) return Error{name + ": cannot open for reading"};
  } catch (const cv::Exception& e) {
    return Error{name + ": not a valid OpenCV YAML/XML file: " + e.err};
  }
  try {
    const cv::FileNode km = fs["camera_matrix"];
    if (km.empty()) return Error{name + ": missing key 'camera_matrix'"};
    cv::Mat K;
    km >> K;
    if (K.empty() || !km.isMap()) return Error{name + ": 'camera_matrix' is not an opencv-matrix"};
    if (K.rows != 3 || K.cols != 3) return Error{name + ": 'camera_matrix' must be 3x3, got " + shape(K)};
    K.convertTo(K, CV_64F);
    config::Intrinsics in;
    in.set_fx(K.at<double>(0, 0));
    in.set_fy(K.at<double>(1, 1));
    in.set_cx(K.at<double>(0, 2));
    in.set_cy(K.at<double>(1, 2));
    if (!(in.fx() > 0) || !(in.fy() > 0))
      return Error{name + ": 'camera_matrix' has fx or fy <= 0"};
    const cv::FileNode dn = fs["distortion_coefficients"];
    if (dn.empty()) return Error{name + ": missing key 'distortion_coefficients'"};
    cv::Mat D;
    dn >> D;
    if (!D.empty()) {
      if (D.rows != 1 && D.cols != 1)
        return Error{name + ": 'distortion_coefficients' must be 1xN or Nx1, got " + shape(D)};
      D.convertTo(D, CV_64F);
      const std::size_t n = D.total();
      if (!validDistortionCount(n))
        return Error{name + ": 'distortion_coefficients' must have 4, 5, 8 or 12 values, got " + std::to_string(n)};
      for (std::size_t i = 0; i < n; ++i) in.add_distortion(D.at<double>(static_cast<int>(i)));
    }
    for (const char* key : {"image_width", "image_height"}) {
      const cv::FileNode node = fs[key];
      if (node.empty()) continue;
      if (!node.isInt() || static_cast<int>(node) <= 0)
        return Error{name + ": '" + key + "' must be a positive integer"};
      if (std::string(key) == "image_width")
        in.set_width(static_cast<unsigned>(static_cast<int>(node)));
      else
        in.set_height(static_cast<unsigned>(static_cast<int>(node)));
    }
    return in;
  } catch (const cv::Exception& e) {
    return Error{name + ": " + e.err};
  }
}

Expected<bool> writeOpenCvIntrinsics(const std::filesystem::path& yaml, const config::Intrinsics& in) {
  auto K = intrinsicMatrix(in);
  if (!K) return Error{K.error().str()};
  try {
    cv::FileStorage fs(yaml.string(), cv::FileStorage::WRITE);
    if (!fs.isOpened()) return Error{yaml.string() + ": cannot open for writing"};
    if (in.has_width()) fs << "image_width" << static_cast<int>(in.width());
    if (in.has_height()) fs << "image_height" << static_cast<int>(in.height());
    fs << "camera_matrix" << cv::Mat(*K);
    cv::Mat D(1, in.distortion_size(), CV_64F);
    for (int i = 0; i < in.distortion_size(); ++i) D.at<double>(i) = in.distortion(i);
    fs << "distortion_coefficients" << D;
  } catch (const cv::Exception& e) {
    return Error{yaml.string() + ": " + e.err};
  }
  return true;
}

}  // namespace panoptes::geometry
