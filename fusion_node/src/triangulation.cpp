#include "panoptes/fusion/triangulation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace panoptes::fusion {
namespace {

constexpr int kMaxIterations = 10;
constexpr double kStepDoneM = 1e-9;  // metres: a Gauss-Newton step this small has converged

// Residual (pixels) and its Jacobian w.r.t. the world point, for one view.
// False when the point is behind the camera.
bool residualAndJacobian(const PointView& v, const cv::Vec3d& X, cv::Vec2d* r, cv::Matx23d* J) {
  const cv::Matx33d& R = v.camera->R();
  const cv::Vec3d c = R * X + v.camera->t();
  if (!(c[2] > 1e-9)) return false;
  const double f = v.camera->focalPx();
  const double iz = 1.0 / c[2];
  (*r)[0] = f * (c[0] * iz - v.normalized.x);
  (*r)[1] = f * (c[1] * iz - v.normalized.y);
  if (J) {
    const cv::Matx23d dpi(f * iz, 0, -f * c[0] * iz * iz, 0, f * iz, -f * c[1] * iz * iz);
    *J = dpi * R;
  }
  return true;
}

double sumSquares(std::span<const PointView> views, const cv::Vec3d& X, bool* ok) {
  double s = 0;
  *ok = true;
  for (const auto& v : views) {
    cv::Vec2d r;
    if (!residualAndJacobian(v, X, &r, nullptr)) {
      *ok = false;
      return 0;
    }
    s += r.dot(r);
  }
  return s;
}

// Gauss-Newton over the free coordinates (3, or x and y with z fixed).
PointEstimate refine(std::span<const PointView> views, cv::Vec3d X, bool on_ground) {
  bool ok = true;
  double cost = sumSquares(views, X, &ok);
  for (int it = 0; ok && it < kMaxIterations; ++it) {
    cv::Matx33d JtJ = cv::Matx33d::zeros();
    cv::Vec3d Jtr(0, 0, 0);
    for (const auto& v : views) {
      cv::Vec2d r;
      cv::Matx23d J;
      residualAndJacobian(v, X, &r, &J);
      JtJ += J.t() * J;
      Jtr += J.t() * r;
    }
    cv::Vec3d step(0, 0, 0);
    if (on_ground) {
      const cv::Matx22d A(JtJ(0, 0), JtJ(0, 1), JtJ(1, 0), JtJ(1, 1));
      const double det = cv::determinant(A);
      if (!(std::abs(det) > 1e-18)) break;
      const cv::Vec2d s = A.inv() * cv::Vec2d(-Jtr[0], -Jtr[1]);
      step = {s[0], s[1], 0};
    } else {
      if (!cv::solve(JtJ, -Jtr, step, cv::DECOMP_CHOLESKY)) break;
    }
    const cv::Vec3d next = X + step;
    bool next_ok = true;
    const double next_cost = sumSquares(views, next, &next_ok);
    if (!next_ok || next_cost > cost) break;
    X = next;
    cost = next_cost;
    if (cv::norm(step) < kStepDoneM) break;
  }
  PointEstimate e;
  e.point = {X[0], X[1], X[2]};
  e.rms_px = views.empty() ? 0 : std::sqrt(cost / static_cast<double>(views.size()));
  return e;
}

}  // namespace

std::optional<PointEstimate> triangulatePoint(std::span<const PointView> views) {
  if (views.size() < 2) return std::nullopt;
  cv::Mat A(static_cast<int>(2 * views.size()), 4, CV_64F);
  int row = 0;
  for (const auto& v : views) {
    const cv::Matx33d& R = v.camera->R();
    const cv::Vec3d& t = v.camera->t();
    const double P[3][4] = {{R(0, 0), R(0, 1), R(0, 2), t[0]},
                            {R(1, 0), R(1, 1), R(1, 2), t[1]},
                            {R(2, 0), R(2, 1), R(2, 2), t[2]}};
    for (int k = 0; k < 4; ++k) {
      A.at<double>(row, k) = v.normalized.x * P[2][k] - P[0][k];
      A.at<double>(row + 1, k) = v.normalized.y * P[2][k] - P[1][k];
    }
    row += 2;
  }
  cv::Mat Xh;
  cv::SVD::solveZ(A, Xh);
  const double w = Xh.at<double>(3);
  if (!(std::abs(w) > 1e-12)) return std::nullopt;
  const cv::Vec3d X(Xh.at<double>(0) / w, Xh.at<double>(1) / w, Xh.at<double>(2) / w);
  bool ok = true;
  sumSquares(views, X, &ok);
  if (!ok) return std::nullopt;  // behind a camera: degenerate
  return refine(views, X, false);
}

std::optional<PointEstimate> triangulateOnGround(std::span<const PointView> views) {
  if (views.empty()) return std::nullopt;
  // Start: ground intersections weighted by the inverse of their covariance
  // under isotropic pixel noise (J J^T; a far or grazing view counts less).
  cv::Matx22d info = cv::Matx22d::zeros();
  cv::Vec2d info_x(0, 0);
  int hits = 0;
  for (const auto& v : views) {
    const auto hit = v.camera->groundHitNormalized(v.normalized);
    if (!hit) continue;
    const cv::Matx22d cov = hit->jacobian * hit->jacobian.t() + cv::Matx22d::eye() * 1e-12;
    const cv::Matx22d w = cov.inv();
    info += w;
    info_x += w * cv::Vec2d(hit->point.x, hit->point.y);
    ++hits;
  }
  if (hits == 0) return std::nullopt;
  const cv::Vec2d start = info.inv() * info_x;
  if (views.size() == 1) {
    PointEstimate e;
    e.point = {start[0], start[1], 0};
    return e;
  }
  return refine(views, cv::Vec3d(start[0], start[1], 0), true);
}

std::optional<double> heightAbove(const cv::Point2d& ground, std::span<const PointView> views) {
  // Camera coordinates of (gx, gy, h): a + h * b. Each view gives
  // x * (a_z + h b_z) = a_x + h b_x (and the same in y), weighted by 1/a_z
  // so that the error is roughly in image units.
  double num = 0, den = 0;
  for (const auto& v : views) {
    const cv::Matx33d& R = v.camera->R();
    const cv::Vec3d a = R * cv::Vec3d(ground.x, ground.y, 0) + v.camera->t();
    const cv::Vec3d b(R(0, 2), R(1, 2), R(2, 2));
    if (!(a[2] > 1e-9)) continue;
    const double w = v.camera->focalPx() / a[2];
    const double m[2] = {v.normalized.x, v.normalized.y};
    for (int k = 0; k < 2; ++k) {
      const double c = w * (m[k] * b[2] - b[k]);
      const double d = w * (a[k] - m[k] * a[2]);
      num += c * d;
      den += c * c;
    }
  }
  if (!(den > 1e-18)) return std::nullopt;
  return num / den;
}

namespace {

constexpr int kRingPoints = 12;

// The sampled body: (x, y, z) offsets from the ground point.
template <class Visit>
bool forBodyPoints(const cv::Point2d& g, double h, const BodyModel& body, Visit visit) {
  static const auto kRing = [] {
    std::array<cv::Point2d, kRingPoints> ring{};
    for (int i = 0; i < kRingPoints; ++i)
      ring[static_cast<std::size_t>(i)] = {std::cos(2 * CV_PI * i / kRingPoints), std::sin(2 * CV_PI * i / kRingPoints)};
    return ring;
  }();
  const double rings[3][2] = {{0, body.foot_radius_m}, {0.5 * h, body.body_radius_m}, {0.85 * h, body.body_radius_m}};
  for (const auto& [z, r] : rings)
    for (const auto& c : kRing)
      if (!visit(cv::Point3d(g.x + r * c.x, g.y + r * c.y, z))) return false;
  return visit(cv::Point3d(g.x, g.y, h));
}

}  // namespace

cv::Point2d footOffsetNormalized(const CameraModel& camera, const cv::Point2d& ground, double height_m,
                                 const BodyModel& body) {
  const auto centre = camera.projectNormalized({ground.x, ground.y, 0});
  if (!centre || body.empty()) return {0, 0};
  double min_x = 1e300, max_x = -1e300, max_y = -1e300;
  const bool ok = forBodyPoints(ground, height_m, body, [&](const cv::Point3d& X) {
    const auto n = camera.projectNormalized(X);
    if (!n) return false;
    min_x = std::min(min_x, n->x);
    max_x = std::max(max_x, n->x);
    max_y = std::max(max_y, n->y);
    return true;
  });
  if (!ok) return {0, 0};
  return {(min_x + max_x) / 2 - centre->x, max_y - centre->y};
}

std::optional<cv::Rect2d> bodyBox(const CameraModel& camera, const cv::Point2d& ground, double height_m,
                                  const BodyModel& body) {
  double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
  const bool ok = forBodyPoints(ground, height_m, body, [&](const cv::Point3d& X) {
    const auto p = camera.project(X);
    if (!p) return false;
    min_x = std::min(min_x, p->x);
    max_x = std::max(max_x, p->x);
    min_y = std::min(min_y, p->y);
    max_y = std::max(max_y, p->y);
    return true;
  });
  if (!ok) return std::nullopt;
  return cv::Rect2d(min_x, min_y, max_x - min_x, max_y - min_y);
}

}  // namespace panoptes::fusion
