#include "panoptes/geometry/ground.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace panoptes::geometry {
namespace {

double cross(Vec2 o, Vec2 a, Vec2 b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); }

double pointSegmentDistance(Vec2 p, Vec2 a, Vec2 b) {
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy));
}

bool onSegment(Vec2 a, Vec2 b, Vec2 p) {
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}

int sign(double v) { return (v > 0) - (v < 0); }

}  // namespace

Polygon::Polygon(std::vector<Vec2> points) : points_(std::move(points)) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  min_ = {kInf, kInf};
  max_ = {-kInf, -kInf};
  for (const Vec2& p : points_) {
    min_ = {std::min(min_.x, p.x), std::min(min_.y, p.y)};
    max_ = {std::max(max_.x, p.x), std::max(max_.y, p.y)};
  }
}

bool Polygon::contains(Vec2 p) const {
  if (!nearBox(p, 0.0)) return false;
  bool inside = false;
  const std::size_t n = points_.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2& a = points_[i];
    const Vec2& b = points_[j];
    if ((a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x) {
      inside = !inside;
    }
  }
  return inside;
}

double Polygon::distanceToEdge(Vec2 p) const {
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = points_.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    best = std::min(best, pointSegmentDistance(p, points_[j], points_[i]));
  }
  return best;
}

Vec2 Polygon::centroid() const {
  Vec2 c;
  for (const Vec2& p : points_) {
    c.x += p.x;
    c.y += p.y;
  }
  if (!points_.empty()) {
    c.x /= static_cast<double>(points_.size());
    c.y /= static_cast<double>(points_.size());
  }
  return c;
}

double Segment::signedDistance(Vec2 p) const {
  const double len = length();
  return len > 0 ? cross(a, b, p) / len : 0.0;
}

bool Segment::intersects(Vec2 p, Vec2 q) const {
  const int d1 = sign(cross(p, q, a));
  const int d2 = sign(cross(p, q, b));
  const int d3 = sign(cross(a, b, p));
  const int d4 = sign(cross(a, b, q));
  if (d1 != d2 && d3 != d4) return true;
  return (d1 == 0 && onSegment(p, q, a)) || (d2 == 0 && onSegment(p, q, b)) ||
         (d3 == 0 && onSegment(a, b, p)) || (d4 == 0 && onSegment(a, b, q));
}

double Segment::length() const { return std::hypot(b.x - a.x, b.y - a.y); }

}  // namespace panoptes::geometry
