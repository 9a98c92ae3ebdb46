#pragma once
// Ground-plane geometry (zones, tripwires; the alarm rules and the
// simulator's expected events): world metres, x and y on the ground,
// z up (docs/architecture.md, Geometry), so "left of a->b" is the counter-clockwise side.

#include <vector>

namespace panoptes::geometry {

struct Vec2 {
  double x = 0;
  double y = 0;
};

// A simple polygon (not self-intersecting), either orientation.
class Polygon {
 public:
  Polygon() = default;
  explicit Polygon(std::vector<Vec2> points);

  // Crossing-number test; a point exactly on an edge may go either way.
  bool contains(Vec2 p) const;
  // Distance from p to the nearest edge, metres (>= 0, inside or outside).
  double distanceToEdge(Vec2 p) const;
  // Cheap reject: false means surely outside by more than `margin` metres.
  bool nearBox(Vec2 p, double margin) const {
    return p.x >= min_.x - margin && p.x <= max_.x + margin && p.y >= min_.y - margin &&
           p.y <= max_.y + margin;
  }
  const std::vector<Vec2>& points() const { return points_; }
  Vec2 centroid() const;  // vertex mean, metres

 private:
  std::vector<Vec2> points_;
  Vec2 min_;
  Vec2 max_;
};

// A directed segment a->b.
struct Segment {
  Vec2 a;
  Vec2 b;
  // Signed distance of p from the line through a and b, metres: positive on
  // the left of a->b (counter-clockwise side), negative on the right.
  double signedDistance(Vec2 p) const;
  // True if the segment p->q touches this one (shared end points count).
  bool intersects(Vec2 p, Vec2 q) const;
  double length() const;
};

}  // namespace panoptes::geometry
