// Walker paths (waypoints, dwell, side by side) and the events a correct
// system should report on them.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "panoptes/geometry/ground.hpp"
#include "world_impl.hpp"

namespace panoptes::sim {

WalkerShape walkerShape(double height_m, double width_m) {
  WalkerShape s;
  s.head_r = 0.065 * height_m;
  s.head_z = height_m - s.head_r;
  s.torso_top = height_m - 2 * s.head_r + 0.01 * height_m;
  s.torso_bottom = 0.47 * height_m;
  s.torso_r = 0.5 * width_m;
  s.leg_top = s.torso_bottom + 0.02 * height_m;
  s.leg_r = 0.36 * width_m;
  return s;
}

}  // namespace panoptes::sim

namespace panoptes::sim::detail {

namespace {

cv::Vec3f rgbOr(const config::Walker& w, bool has, const config::Rgb& c, std::uint64_t seed,
                std::uint64_t slot) {
  if (has)
    return {static_cast<float>(c.b()), static_cast<float>(c.g()), static_cast<float>(c.r())};
  const std::uint64_t h = mix(seed, w.id(), slot);
  return {static_cast<float>(40 + (h & 0xff) % 200), static_cast<float>(40 + ((h >> 8) & 0xff) % 200),
          static_cast<float>(40 + ((h >> 16) & 0xff) % 200)};
}

// Position and velocity of a waypoint walker at time t (seconds from start).
struct Leg {
  double t0, t1;  // moving from a (at t0) to b (arrive t1), then dwell to t2
  double t2;
  cv::Point2d a, b;
};

}  // namespace

bool buildTracks(const config::Scenario& s, int frames, double fps, std::vector<WalkerTrack>* tracks,
                 std::string* error) {
  tracks->clear();
  std::set<std::uint32_t> ids;
  std::map<std::uint32_t, std::size_t> index;
  for (const auto& w : s.walkers()) {
    const std::string name = "walkers[id " + std::to_string(w.id()) + "]";
    if (w.id() == 0 || !ids.insert(w.id()).second) {
      *error = name + ": id must be > 0 and unique";
      return false;
    }
    if (!(w.height_m() > 0.3) || !(w.width_m() > 0.1)) {
      *error = name + ": height_m must be > 0.3 and width_m > 0.1";
      return false;
    }
    if (w.beside() == 0 && w.waypoints_size() < 2) {
      *error = name + ": needs at least 2 waypoints (or `beside`)";
      return false;
    }
    for (int i = 1; i < w.waypoints_size(); ++i)
      if (!(w.waypoints(i).speed_mps() > 0)) {
        *error = name + ": waypoints[" + std::to_string(i) + "].speed_mps must be > 0";
        return false;
      }
    WalkerTrack t;
    t.id = w.id();
    t.height_m = w.height_m();
    t.width_m = w.width_m();
    t.look.shirt = rgbOr(w, w.has_shirt(), w.shirt(), s.seed(), 1);
    t.look.trousers = rgbOr(w, w.has_trousers(), w.trousers(), s.seed(), 2);
    t.look.stripe = rgbOr(w, w.has_stripe(), w.stripe(), s.seed(), 3);
    t.look.hair = rgbOr(w, w.has_hair(), w.hair(), s.seed(), 4);
    const double skin = unit(mix(s.seed(), w.id(), 5));
    t.look.skin = cv::Vec3f(static_cast<float>(90 + 60 * skin), static_cast<float>(120 + 60 * skin),
                            static_cast<float>(160 + 60 * skin));
    switch (w.pattern()) {
      case config::PATTERN_HSTRIPES: t.look.pattern = Pattern::kHStripes; break;
      case config::PATTERN_VSTRIPES: t.look.pattern = Pattern::kVStripes; break;
      case config::PATTERN_CHECKS: t.look.pattern = Pattern::kChecks; break;
      default: t.look.pattern = Pattern::kPlain; break;
    }
    const auto n = static_cast<std::size_t>(frames);
    t.position.assign(n, {0, 0});
    t.velocity.assign(n, {0, 0});
    t.heading.assign(n, {1, 0});
    t.active.assign(n, 0);
    index[w.id()] = tracks->size();
    tracks->push_back(std::move(t));
  }

  // Waypoint walkers first.
  for (int wi = 0; wi < s.walkers_size(); ++wi) {
    const auto& w = s.walkers(wi);
    if (w.beside() != 0) continue;
    WalkerTrack& t = (*tracks)[static_cast<std::size_t>(wi)];
    std::vector<Leg> legs;
    double now = w.start_s() + w.waypoints(0).dwell_s();
    // A standing start is a zero-length leg.
    legs.push_back({w.start_s(), w.start_s(), now, {w.waypoints(0).x(), w.waypoints(0).y()},
                    {w.waypoints(0).x(), w.waypoints(0).y()}});
    for (int i = 1; i < w.waypoints_size(); ++i) {
      const cv::Point2d a(w.waypoints(i - 1).x(), w.waypoints(i - 1).y());
      const cv::Point2d b(w.waypoints(i).x(), w.waypoints(i).y());
      const double dur = cv::norm(b - a) / w.waypoints(i).speed_mps();
      legs.push_back({now, now + dur, now + dur + w.waypoints(i).dwell_s(), a, b});
      now += dur + w.waypoints(i).dwell_s();
    }
    cv::Point2d heading(1, 0);
    for (const auto& l : legs)
      if (cv::norm(l.b - l.a) > 1e-9) {
        heading = (l.b - l.a) / cv::norm(l.b - l.a);
        break;
      }
    std::size_t li = 0;
    for (int f = 0; f < frames; ++f) {
      const double time = f / fps;
      const auto fi = static_cast<std::size_t>(f);
      if (time < w.start_s() || time > now) {
        t.heading[fi] = heading;
        continue;
      }
      while (li + 1 < legs.size() && time > legs[li].t2) ++li;
      const Leg& l = legs[li];
      t.active[fi] = 1;
      if (time < l.t1) {
        const double a = (time - l.t0) / (l.t1 - l.t0);
        t.position[fi] = l.a + a * (l.b - l.a);
        const cv::Point2d d = l.b - l.a;
        heading = d / cv::norm(d);
        t.velocity[fi] = d / (l.t1 - l.t0);
      } else {
        t.position[fi] = l.b;
        t.velocity[fi] = {0, 0};
      }
      t.heading[fi] = heading;
    }
  }

  // Walkers beside another: the leader's path shifted sideways, with the
  // leader's heading smoothed over +-0.5 s so corners are rounded.
  for (int wi = 0; wi < s.walkers_size(); ++wi) {
    const auto& w = s.walkers(wi);
    if (w.beside() == 0) continue;
    auto it = index.find(w.beside());
    if (it == index.end() || s.walkers(static_cast<int>(it->second)).beside() != 0) {
      *error = "walkers[id " + std::to_string(w.id()) +
               "].beside: must name a walker that follows waypoints";
      return false;
    }
    const WalkerTrack& lead = (*tracks)[it->second];
    WalkerTrack& t = (*tracks)[static_cast<std::size_t>(wi)];
    const int half = std::max(1, static_cast<int>(std::lround(0.5 * fps)));
    for (int f = 0; f < frames; ++f) {
      const auto fi = static_cast<std::size_t>(f);
      cv::Point2d h(0, 0);
      for (int g = std::max(0, f - half); g <= std::min(frames - 1, f + half); ++g)
        h += lead.heading[static_cast<std::size_t>(g)];
      h = cv::norm(h) > 1e-9 ? h / cv::norm(h) : lead.heading[fi];
      const cv::Point2d left(-h.y, h.x);
      t.position[fi] = lead.position[fi] + w.beside_offset_m() * left;
      t.heading[fi] = h;
      t.active[fi] = lead.active[fi];
    }
    for (int f = 0; f < frames; ++f) {
      const auto fi = static_cast<std::size_t>(f);
      if (!t.active[fi]) continue;
      const int f0 = (f > 0 && t.active[fi - 1]) ? f - 1 : f;
      const int f1 = (f + 1 < frames && t.active[fi + 1]) ? f + 1 : f;
      if (f1 > f0)
        t.velocity[fi] = (t.position[static_cast<std::size_t>(f1)] - t.position[static_cast<std::size_t>(f0)]) *
                         (fps / (f1 - f0));
    }
  }
  return true;
}

namespace {

geometry::Polygon polygonOf(const config::Zone& z) {
  std::vector<geometry::Vec2> points;
  for (const auto& p : z.points()) points.push_back({p.x(), p.y()});
  return geometry::Polygon(std::move(points));
}

double side(const config::Tripwire& w, const cv::Point2d& p) {
  const double bx = w.b().x() - w.a().x(), by = w.b().y() - w.a().y();
  return bx * (p.y - w.a().y()) - by * (p.x - w.a().x());
}

// The segments p0-p1 and the tripwire intersect.
bool crosses(const config::Tripwire& w, const cv::Point2d& p0, const cv::Point2d& p1) {
  const double s0 = side(w, p0), s1 = side(w, p1);
  if ((s0 > 0) == (s1 > 0) || s0 == 0) return false;
  const cv::Point2d a(w.a().x(), w.a().y()), b(w.b().x(), w.b().y());
  auto cr = [](cv::Point2d u, cv::Point2d v) { return u.x * v.y - u.y * v.x; };
  const double t0 = cr(a - p0, p1 - p0), t1 = cr(b - p0, p1 - p0);
  return (t0 > 0) != (t1 > 0);
}

ExpectedEvent event(double time, const char* kind, const WalkerTrack& t, std::size_t f) {
  ExpectedEvent e;
  e.time_s = time;
  e.kind = kind;
  e.walker_id = t.id;
  e.position = {t.position[f].x, t.position[f].y, 0};
  return e;
}

}  // namespace

std::vector<ExpectedEvent> computeEvents(const config::Site& site, const std::vector<WalkerTrack>& tracks,
                                         double fps) {
  std::vector<ExpectedEvent> out;
  auto ruleFor = [&site](config::RuleKind kind, const std::string& where, int direction) {
    for (const auto& r : site.rules()) {
      if (r.kind() != kind) continue;
      if (kind == config::RULE_TRIPWIRE) {
        if (r.tripwire() == where && (r.direction() == config::DIRECTION_ANY || r.direction() == direction))
          return r.id();
      } else if (kind == config::RULE_SPEED) {
        if (r.zone().empty()) return r.id();
      } else if (r.zone() == where) {
        return r.id();
      }
    }
    return std::string();
  };
  auto ruleById = [&site](const std::string& id) -> const config::Rule* {
    if (id.empty()) return nullptr;
    for (const auto& r : site.rules())
      if (r.id() == id) return &r;
    return nullptr;
  };

  for (const auto& t : tracks) {
    const std::size_t n = t.position.size();
    // Zones: entry / exit on the first frame inside / outside; loitering when
    // a stay reaches the rule's dwell time.
    for (const auto& z : site.zones()) {
      const geometry::Polygon zone = polygonOf(z);
      // In when inside the polygon; out when beyond its edge by the zone
      // rule's hysteresis (as the rule decides it), or gone.
      const std::string zone_rule = ruleFor(config::RULE_ZONE_INTRUSION, z.id(), 0);
      const config::Rule* rule = ruleById(zone_rule);
      // (Without an intrusion rule: the first rule on the zone's.)
      const config::Rule* shaping = rule;
      for (const auto& r : site.rules())
        if (shaping == nullptr && r.zone() == z.id()) shaping = &r;
      const double hysteresis = shaping != nullptr ? shaping->hysteresis() : 0.0;
      bool inside = false;
      double entered = 0;
      bool loiter_reported = false;
      std::size_t entered_at = 0;  // into out: this stay's zone_enter
      for (std::size_t f = 0; f < n; ++f) {
        const double time = static_cast<double>(f) / fps;
        const geometry::Vec2 p{t.position[f].x, t.position[f].y};
        const bool now_in = t.active[f] && (zone.contains(p) || (inside && zone.distanceToEdge(p) <= hysteresis));
        if (now_in && !inside) {
          auto e = event(time, "zone_enter", t, f);
          e.where = z.id();
          e.rule_id = zone_rule;
          entered_at = out.size();
          out.push_back(e);
          entered = time;
          loiter_reported = false;
        } else if (!now_in && inside) {
          auto e = event(time, "zone_exit", t, t.active[f] ? f : f - 1);
          e.where = z.id();
          e.rule_id = zone_rule;
          // A stay shorter than the rule's debounce raises nothing: neither
          // its entry nor its exit is an alarm (a corner cut in 0.2 s).
          // (The last frame inside was one frame ago.)
          if (rule != nullptr && time - 1.0 / fps - entered < rule->debounce_s() - 1e-9) {
            e.rule_id.clear();
            out[entered_at].rule_id.clear();
          }
          out.push_back(e);
        }
        inside = now_in;
        if (inside && !loiter_reported) {
          for (const auto& r : site.rules()) {
            if (r.kind() != config::RULE_LOITERING || r.zone() != z.id()) continue;
            if (time - entered >= r.dwell_s()) {
              auto e = event(time, "loitering", t, f);
              e.where = z.id();
              e.rule_id = r.id();
              out.push_back(e);
              loiter_reported = true;
              break;
            }
          }
        }
      }
    }
    // Tripwires: the step between two consecutive active frames crosses.
    for (const auto& w : site.tripwires()) {
      for (std::size_t f = 1; f < n; ++f) {
        if (!t.active[f] || !t.active[f - 1] || !crosses(w, t.position[f - 1], t.position[f])) continue;
        const bool a_to_b = side(w, t.position[f - 1]) > 0;
        auto e = event(static_cast<double>(f) / fps, "tripwire", t, f);
        e.where = w.id();
        e.direction = a_to_b ? "a_to_b" : "b_to_a";
        e.rule_id = ruleFor(config::RULE_TRIPWIRE, w.id(), a_to_b ? config::A_TO_B : config::B_TO_A);
        out.push_back(e);
      }
    }
    // Running: speed above a speed rule's threshold (or 2.5 m/s, the
    // schema default, when there is none); one event per episode, re-armed
    // when the speed falls below threshold - hysteresis.
    double threshold = 2.5, hysteresis = 0.1;
    std::string rule_id;
    for (const auto& r : site.rules())
      if (r.kind() == config::RULE_SPEED && r.zone().empty()) {
        threshold = r.speed_mps();
        hysteresis = r.hysteresis();
        rule_id = r.id();
        break;
      }
    bool running = false;
    for (std::size_t f = 0; f < n; ++f) {
      const double speed = t.active[f] ? cv::norm(t.velocity[f]) : 0.0;
      if (!running && speed > threshold) {
        auto e = event(static_cast<double>(f) / fps, "running", t, f);
        e.rule_id = rule_id;
        out.push_back(e);
        running = true;
      } else if (running && speed < threshold - hysteresis) {
        running = false;
      }
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const ExpectedEvent& a, const ExpectedEvent& b) {
    return a.time_s < b.time_s || (a.time_s == b.time_s && a.walker_id < b.walker_id);
  });
  return out;
}

}  // namespace panoptes::sim::detail
