#include "panoptes/fusion/triangulation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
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

// Gauss-Newton over the free coordinates (3, or x and y with z fixed). The
// cost at each point is summed with its Jacobian; a step that raises it is
// undone and ends the iteration.
PointEstimate refine(std::span<const PointView> views, cv::Vec3d X, bool on_ground, int max_iterations) {
  cv::Vec3d previous = X;
  double previous_cost = std::numeric_limits<double>::infinity();
  double cost = 0;
  for (int it = 0; it <= max_iterations; ++it) {
    cv::Matx33d JtJ = cv::Matx33d::zeros();
    cv::Vec3d Jtr(0, 0, 0);
    cost = 0;
    bool ok = true;
    for (const auto& v : views) {
      cv::Vec2d r;
      cv::Matx23d J;
      if (!residualAndJacobian(v, X, &r, &J)) {
        ok = false;
        break;
      }
      cost += r.dot(r);
      JtJ += J.t() * J;
      Jtr += J.t() * r;
    }
    if (!ok || cost > previous_cost) {
      X = previous;
      cost = previous_cost;
      break;
    }
    if (it == max_iterations) break;
    cv::Vec3d step(0, 0, 0);
    if (on_ground) {
      const double det = JtJ(0, 0) * JtJ(1, 1) - JtJ(0, 1) * JtJ(1, 0);
      if (!(std::abs(det) > 1e-18)) break;
      step = {-(JtJ(1, 1) * Jtr[0] - JtJ(0, 1) * Jtr[1]) / det, -(-JtJ(1, 0) * Jtr[0] + JtJ(0, 0) * Jtr[1]) / det, 0};
    } else if (!cv::solve(JtJ, -Jtr, step, cv::DECOMP_CHOLESKY)) {
      break;
    }
    previous = X;
    previous_cost = cost;
    X += step;
    if (cv::norm(step) < kStepDoneM) max_iterations = it + 1;  // one more pass for the final cost
  }
  PointEstimate e;
  e.point = {X[0], X[1], X[2]};
  e.rms_px = views.empty() || !std::isfinite(cost) ? 0 : std::sqrt(cost / static_cast<double>(views.size()));
  return e;
}

}  // namespace

std::optional<PointEstimate> triangulatePoint(std::span<const PointView> views) {
  if (views.size() < 2) return std::nullopt;
  // Linear N-view triangulation (DLT): each view gives two rows
  // x * P3 - P1 and y * P3 - P2 of A [X; 1] = 0 (P = [R | t], normalized
  // coordinates). With the point finite, [X; 1] solves the 3x3 normal
  // equations of A[:, :3] X = -A[:, 3], without an SVD or allocation.
  cv::Matx33d AtA = cv::Matx33d::zeros();
  cv::Vec3d Atb(0, 0, 0);
  for (const auto& v : views) {
    const cv::Matx33d& R = v.camera->R();
    const cv::Vec3d& t = v.camera->t();
    const double m[2] = {v.normalized.x, v.normalized.y};
    for (int k = 0; k < 2; ++k) {
      const cv::Vec3d a(m[k] * R(2, 0) - R(k, 0), m[k] * R(2, 1) - R(k, 1), m[k] * R(2, 2) - R(k, 2));
      const double b = -(m[k] * t[2] - t[k]);
      AtA += a * a.t();
      Atb += a * b;
    }
  }
  cv::Vec3d X;
  if (!cv::solve(AtA, Atb, X, cv::DECOMP_CHOLESKY)) return std::nullopt;
  for (const auto& v : views) {
    cv::Vec2d r;
    if (!residualAndJacobian(v, X, &r, nullptr)) return std::nullopt;  // behind a camera: degenerate
  }
  return refine(views, X, false, kMaxIterations);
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
  return refine(views, cv::Vec3d(start[0], start[1], 0), true, kMaxIterations);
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

cv::Point2d footOffsetNormalized(const geometry::CameraModel& camera, const cv::Point2d& ground, double height_m,
                                 const BodyModel& body) {
  if (body.empty()) return {0, 0};
  // Camera coordinates of a body point g + d: R g + t + R d, with R d from
  // R's columns (inlined: this runs for every view of every target).
  const cv::Matx33d& R = camera.R();
  const cv::Vec3d c0 = R * cv::Vec3d(ground.x, ground.y, 0) + camera.t();
  if (!(c0[2] > 1e-9)) return {0, 0};
  const cv::Vec3d ex(R(0, 0), R(1, 0), R(2, 0)), ey(R(0, 1), R(1, 1), R(2, 1)), ez(R(0, 2), R(1, 2), R(2, 2));
  double min_x = 1e300, max_x = -1e300, max_y = -1e300;
  const bool ok = forBodyPoints({0, 0}, height_m, body, [&](const cv::Point3d& d) {
    const cv::Vec3d c = c0 + ex * d.x + ey * d.y + ez * d.z;
    if (!(c[2] > 1e-9)) return false;
    const double iz = 1.0 / c[2];
    min_x = std::min(min_x, c[0] * iz);
    max_x = std::max(max_x, c[0] * iz);
    max_y = std::max(max_y, c[1] * iz);
    return true;
  });
  if (!ok) return {0, 0};
  return {(min_x + max_x) / 2 - c0[0] / c0[2], max_y - c0[1] / c0[2]};
}

std::optional<cv::Rect2d> bodyBox(const geometry::CameraModel& camera, const cv::Point2d& ground, double height_m,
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
