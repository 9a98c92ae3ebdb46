// The map: a top-down view of the site (ground grid, zones, tripwires,
// cameras), the 3-D targets with their recent paths, the alarms as they are
// raised and cleared and, for a synthetic scenario, the true walkers as faint
// dots. One frame per camera frame period.
#include <algorithm>
#include <cmath>
#include <deque>
#include <map>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/common/time.hpp"
#include "panoptes/geometry/camera_model.hpp"
#include "report.hpp"

namespace panoptes::report {

namespace {

constexpr double kTrailS = 4.0;       // seconds of path drawn behind a target
constexpr double kFlashS = 1.5;       // a raised alarm's ring, seconds
constexpr int kPanelWidth = 420;      // text panel, pixels
constexpr int kMaxMapWidth = 900;     // map area, pixels
constexpr int kMaxMapHeight = 680;

struct Bounds {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  void add(double x, double y) {
    x0 = std::min(x0, x); y0 = std::min(y0, y);
    x1 = std::max(x1, x); y1 = std::max(y1, y);
  }
  bool valid() const { return x1 > x0 && y1 > y0; }
  bool contains(double x, double y, double margin) const {
    return x > x0 - margin && x < x1 + margin && y > y0 - margin && y < y1 + margin;
  }
};

struct CameraMark {
  std::string id;
  cv::Point2d pos;
  cv::Point2d dir;  // optical axis on the ground, unit (or zero when looking straight down)
};

// Where the camera stands and where it looks, from the one camera model
// (which checks the calibration); nullopt for a camera it refuses.
std::optional<CameraMark> cameraMark(const config::Camera& c, const std::filesystem::path& site_dir) {
  const auto model = geometry::CameraModel::fromCalibration(c.id(), c.calibration(), site_dir);
  if (!model) return std::nullopt;
  const cv::Vec3d centre = model->center();
  const cv::Vec3d axis = model->R().t() * cv::Vec3d(0, 0, 1);
  CameraMark m{c.id(), {centre[0], centre[1]}, {axis[0], axis[1]}};
  const double n = std::hypot(m.dir.x, m.dir.y);
  m.dir = n > 1e-6 ? m.dir / n : cv::Point2d(0, 0);
  return m;
}

class MapCanvas {
 public:
  MapCanvas(const Bounds& b) : b_(b) {
    scale_ = std::min(kMaxMapWidth / (b.x1 - b.x0), kMaxMapHeight / (b.y1 - b.y0));
    map_size_ = cv::Size(static_cast<int>(std::lround((b.x1 - b.x0) * scale_)) & ~1,
                         static_cast<int>(std::lround((b.y1 - b.y0) * scale_)) & ~1);
    map_size_.height = std::max(map_size_.height, 480);  // room for the panel's text
  }
  cv::Size size() const { return {map_size_.width + kPanelWidth, map_size_.height}; }
  int mapWidth() const { return map_size_.width; }
  // World metres (z up) to pixels (y down).
  cv::Point px(double x, double y) const {
    return {static_cast<int>(std::lround((x - b_.x0) * scale_)), static_cast<int>(std::lround((b_.y1 - y) * scale_))};
  }
  int metres(double m) const { return std::max(1, static_cast<int>(std::lround(m * scale_))); }
  const Bounds& bounds() const { return b_; }

 private:
  Bounds b_;
  double scale_ = 1;
  cv::Size map_size_;
};

void text(cv::Mat& img, const std::string& s, cv::Point at, double size, const cv::Scalar& colour, int thickness = 1) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, size, colour, thickness, cv::LINE_AA);
}

std::string targetsOf(const msg::Alarm& a) {
  std::string s;
  for (auto id : a.target_ids()) s += (s.empty() ? "#" : ",#") + std::to_string(id);
  return s;
}

// The static part: ground, grid, area, zones, tripwires, cameras.
cv::Mat background(const Run& run, const MapCanvas& m, const std::vector<CameraMark>& cams) {
  cv::Mat img(m.size(), CV_8UC3, cv::Scalar(38, 34, 30));
  const Bounds& b = m.bounds();
  for (double x = std::ceil(b.x0); x <= b.x1; x += 1)
    cv::line(img, m.px(x, b.y0), m.px(x, b.y1), std::fmod(x, 5.0) == 0 ? cv::Scalar(70, 66, 60) : cv::Scalar(52, 48, 44), 1);
  for (double y = std::ceil(b.y0); y <= b.y1; y += 1)
    cv::line(img, m.px(b.x0, y), m.px(b.x1, y), std::fmod(y, 5.0) == 0 ? cv::Scalar(70, 66, 60) : cv::Scalar(52, 48, 44), 1);
  const auto& s = run.site.site;
  if (s.area_max_x() > s.area_min_x() && s.area_max_y() > s.area_min_y())
    cv::rectangle(img, m.px(s.area_min_x(), s.area_max_y()), m.px(s.area_max_x(), s.area_min_y()), {110, 110, 110}, 1);
  text(img, "1 m grid", {8, img.rows - 10}, 0.4, {110, 110, 110});
  for (const auto& c : cams) {
    const cv::Point p = m.px(c.pos.x, c.pos.y);
    cv::line(img, p, m.px(c.pos.x + 0.8 * c.dir.x, c.pos.y + 0.8 * c.dir.y), {200, 200, 200}, 1, cv::LINE_AA);
    cv::rectangle(img, p - cv::Point(5, 5), p + cv::Point(5, 5), {200, 200, 200}, cv::FILLED);
    text(img, c.id, p + cv::Point(8, -6), 0.45, {220, 220, 220});
  }
  return img;
}

void drawZones(cv::Mat& img, const Run& run, const MapCanvas& m, const std::map<std::string, msg::Alarm>& active) {
  cv::Mat overlay = img.clone();
  for (const auto& z : run.site.site.zones()) {
    std::vector<cv::Point> poly;
    for (const auto& p : z.points()) poly.push_back(m.px(p.x(), p.y()));
    if (poly.size() < 3) continue;
    const bool alarmed = std::any_of(active.begin(), active.end(), [&](const auto& a) { return a.second.zone_id() == z.id(); });
    cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{poly}, alarmed ? cv::Scalar(40, 40, 200) : cv::Scalar(120, 90, 40));
  }
  cv::addWeighted(overlay, 0.35, img, 0.65, 0, img);
  for (const auto& z : run.site.site.zones()) {
    std::vector<cv::Point> poly;
    for (const auto& p : z.points()) poly.push_back(m.px(p.x(), p.y()));
    if (poly.size() < 3) continue;
    cv::polylines(img, poly, true, {200, 160, 90}, 1, cv::LINE_AA);
    text(img, z.name().empty() ? z.id() : z.name(), poly[0] + cv::Point(4, -4), 0.45, {220, 190, 120});
  }
}

void drawTripwires(cv::Mat& img, const Run& run, const MapCanvas& m, const std::vector<msg::Alarm>& recent) {
  for (const auto& w : run.site.site.tripwires()) {
    const cv::Point a = m.px(w.a().x(), w.a().y()), b = m.px(w.b().x(), w.b().y());
    const bool flash = std::any_of(recent.begin(), recent.end(), [&](const msg::Alarm& x) { return x.zone_id() == w.id(); });
    const cv::Scalar colour = flash ? cv::Scalar(60, 60, 255) : cv::Scalar(60, 200, 240);
    cv::line(img, a, b, colour, flash ? 4 : 2, cv::LINE_AA);
    // An a_to_b crossing goes from the left of a->b to its right: the arrow
    // points right, (dy, -dx) in world metres (z up).
    const double wx = w.b().x() - w.a().x(), wy = w.b().y() - w.a().y();
    const double n = std::hypot(wx, wy);
    if (n > 1e-9) {
      const double mx = (w.a().x() + w.b().x()) / 2, my = (w.a().y() + w.b().y()) / 2;
      cv::arrowedLine(img, m.px(mx, my), m.px(mx + 0.6 * wy / n, my - 0.6 * wx / n), colour, 1, cv::LINE_AA, 0, 0.3);
    }
    text(img, (w.name().empty() ? w.id() : w.name()) + " (a->b)", b + cv::Point(6, 0), 0.45, colour);
  }
}

}  // namespace

std::optional<VideoInfo> writeMap(Run& run, const std::filesystem::path& out) {
  std::vector<const msg::Targets3D*> steps;
  for (const auto& s : run.steps) steps.push_back(&s);
  std::stable_sort(steps.begin(), steps.end(), [](auto* a, auto* b) { return a->time_ns() < b->time_ns(); });
  if (steps.empty()) {
    run.notes.push_back("map: no 3-D steps recorded; no map written");
    return std::nullopt;
  }
  const auto& site = run.site.site;
  Bounds b;
  if (site.area_max_x() > site.area_min_x() && site.area_max_y() > site.area_min_y()) {
    b.add(site.area_min_x(), site.area_min_y());
    b.add(site.area_max_x(), site.area_max_y());
  } else {
    for (const auto& z : site.zones())
      for (const auto& p : z.points()) b.add(p.x(), p.y());
    for (const auto& w : site.tripwires()) {
      b.add(w.a().x(), w.a().y());
      b.add(w.b().x(), w.b().y());
    }
    for (const auto* s : steps)
      for (const auto& t : s->targets())
        if (std::isfinite(t.position().x()) && std::isfinite(t.position().y())) b.add(t.position().x(), t.position().y());
  }
  if (!b.valid()) {
    b.add(-5, -5);
    b.add(5, 5);
  }
  std::vector<CameraMark> cams;
  for (const auto& c : site.cameras()) {
    if (!c.enabled()) continue;
    auto mark = cameraMark(c, run.site.dir);
    if (mark && b.contains(mark->pos.x, mark->pos.y, 3.0)) cams.push_back(*mark);
  }
  for (const auto& c : cams) b.add(c.pos.x, c.pos.y);
  b.x0 -= 1.0; b.y0 -= 1.0; b.x1 += 1.0; b.y1 += 1.0;
  const MapCanvas m(b);
  const cv::Mat still = background(run, m, cams);

  double fps = 0;
  for (const auto& c : site.cameras())
    if (c.enabled() && c.has_synthetic() && c.synthetic().has_fps()) fps = std::max(fps, c.synthetic().fps());
  if (fps <= 0 && run.world) fps = run.world->fps();
  if (fps <= 0) fps = 15;

  cv::VideoWriter writer = openVideo(out, fps, m.size());
  if (!writer.isOpened()) {
    run.notes.push_back("map: cannot write " + out.string());
    return std::nullopt;
  }
  std::vector<const msg::Alarm*> alarms;
  for (const auto& a : run.alarms) alarms.push_back(&a);
  std::stable_sort(alarms.begin(), alarms.end(), [](auto* x, auto* y) { return x->time_ns() < y->time_ns(); });

  const Nanos t0 = steps.front()->time_ns(), t1 = steps.back()->time_ns();
  const Nanos origin = run.world ? run.start_ns : t0;  // times shown relative to it
  const Nanos period = fromSeconds(1.0 / fps);
  VideoInfo info{out.string(), 0, m.size().width, m.size().height, fps};
  std::map<std::uint64_t, std::deque<std::pair<Nanos, cv::Point2d>>> trails;
  std::map<std::string, msg::Alarm> active;
  std::deque<std::pair<Nanos, msg::Alarm>> flashes;
  std::deque<std::string> log;
  std::size_t si = 0, ai = 0;
  const msg::Targets3D* current = nullptr;
  cv::Mat img;
  for (Nanos t = t0; t <= t1 + period / 2; t += period) {
    while (si < steps.size() && steps[si]->time_ns() <= t) {
      current = steps[si++];
      for (const auto& x : current->targets()) {
        if (x.state() == msg::TARGET_DELETED || x.state() == msg::TARGET_TENTATIVE) continue;
        trails[x.global_id()].emplace_back(current->time_ns(), cv::Point2d(x.position().x(), x.position().y()));
      }
    }
    while (ai < alarms.size() && alarms[ai]->time_ns() <= t) {
      const msg::Alarm& a = *alarms[ai++];
      const std::string when = fixed(toSeconds(a.time_ns() - origin), 1, 6) + " s";
      if (a.state() == msg::RAISED) {
        active[a.alarm_id()] = a;
        flashes.emplace_back(a.time_ns(), a);
        log.push_back(when + "  RAISED  " + a.rule_id() + " " + targetsOf(a));
      } else if (a.state() == msg::CLEARED) {
        active.erase(a.alarm_id());
        log.push_back(when + "  cleared " + a.rule_id() + " " + targetsOf(a));
      } else {
        active[a.alarm_id()] = a;
      }
      while (log.size() > 12) log.pop_front();
    }
    while (!flashes.empty() && t - flashes.front().first > fromSeconds(kFlashS)) flashes.pop_front();
    for (auto it = trails.begin(); it != trails.end();) {
      auto& d = it->second;
      while (!d.empty() && t - d.front().first > fromSeconds(kTrailS)) d.pop_front();
      it = d.empty() ? trails.erase(it) : std::next(it);
    }

    still.copyTo(img);
    drawZones(img, run, m, active);
    std::vector<msg::Alarm> recent;
    for (const auto& f : flashes) recent.push_back(f.second);
    drawTripwires(img, run, m, recent);
    // Ground truth: faint dots.
    if (run.world) {
      const int frame = static_cast<int>(std::lround(toSeconds(t - run.start_ns) * run.world->fps()));
      if (frame >= 0 && frame < run.world->frameCount())
        for (const auto& w : run.world->walkers(frame)) {
          if (!w.active) continue;
          const cv::Point p = m.px(w.position.x, w.position.y);
          cv::circle(img, p, 3, {120, 120, 120}, cv::FILLED, cv::LINE_AA);
          text(img, "w" + std::to_string(w.id), p + cv::Point(4, 12), 0.35, {120, 120, 120});
        }
    }
    for (const auto& [id, d] : trails) {
      std::vector<cv::Point> pts;
      for (const auto& [_, p] : d) pts.push_back(m.px(p.x, p.y));
      cv::polylines(img, pts, false, idColour(id), 1, cv::LINE_AA);
    }
    int confirmed = 0, tentative = 0, coasting = 0;
    if (current) {
      for (const auto& x : current->targets()) {
        if (x.state() == msg::TARGET_DELETED) continue;
        const cv::Point p = m.px(x.position().x(), x.position().y());
        const cv::Scalar c = idColour(x.global_id());
        const int r = std::max(4, m.metres(0.22));
        if (x.state() == msg::TARGET_CONFIRMED) {
          ++confirmed;
          cv::circle(img, p, r, c, cv::FILLED, cv::LINE_AA);
        } else if (x.state() == msg::TARGET_COASTING) {
          ++coasting;
          cv::circle(img, p, r, c, 2, cv::LINE_AA);
        } else {
          ++tentative;
          cv::circle(img, p, r / 2, c, 1, cv::LINE_AA);
          continue;  // no label for tentative ones
        }
        text(img, "#" + std::to_string(x.global_id()), p + cv::Point(r + 2, -r), 0.5, c, 1);
      }
    }
    for (const auto& [when, a] : flashes) {
      const double age = toSeconds(t - when) / kFlashS;
      const cv::Point p = m.px(a.where().x(), a.where().y());
      cv::circle(img, p, m.metres(0.3 + 0.9 * age), {60, 60, 255}, 2, cv::LINE_AA);
    }
    // The panel.
    const int x0 = m.mapWidth() + 12;
    cv::rectangle(img, {m.mapWidth(), 0}, {img.cols, img.rows}, {24, 22, 20}, cv::FILLED);
    int y = 24;
    auto line = [&](const std::string& s, const cv::Scalar& c = {225, 225, 225}, double size = 0.48) {
      text(img, s, {x0, y}, size, c);
      y += 20;
    };
    line("Panoptes - site '" + site.name() + "'", {255, 255, 255}, 0.55);
    line((run.world ? "scenario t = " : "t = ") + fixed(toSeconds(t - origin), 1) + " s" + "   " + formatIso(t).substr(11, 12));
    line(current ? "step " + std::to_string(current->step()) + ": " + std::to_string(confirmed) + " confirmed, " +
                       std::to_string(coasting) + " coasting, " + std::to_string(tentative) + " tentative"
                 : "no step yet");
    y += 8;
    line("Active alarms: " + std::to_string(active.size()), active.empty() ? cv::Scalar(180, 180, 180) : cv::Scalar(90, 90, 255));
    int shown = 0;
    for (const auto& [id, a] : active) {
      if (++shown > 6) { line("  ...", {90, 90, 255}); break; }
      line("  " + a.rule_id() + " " + targetsOf(a) + "  " + fixed(toSeconds(t - a.raised_time_ns()), 0) + " s", {90, 90, 255});
    }
    y += 8;
    line("Alarm log:", {180, 180, 180});
    for (const auto& l : log) line(l, l.find("RAISED") != std::string::npos ? cv::Scalar(120, 120, 255) : cv::Scalar(170, 170, 170), 0.42);
    y = img.rows - 50;
    line("filled: confirmed target, ring: coasting", {150, 150, 150}, 0.4);
    if (run.world) line("grey dots: true walkers (ground truth)", {150, 150, 150}, 0.4);
    writer.write(img);
    ++info.frames;
  }
  writer.release();
  return info;
}

}  // namespace panoptes::report
