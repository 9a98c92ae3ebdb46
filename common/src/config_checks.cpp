// Semantic checks of a Site, each naming the field it is about.
#include <arpa/inet.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <set>
#include <string>

#include "panoptes/common/config.hpp"
#include "panoptes/common/redact.hpp"

namespace panoptes::config {

namespace {

std::string idx(std::string_view name, int i) { return std::string(name) + "[" + std::to_string(i) + "]"; }

class Checker {
 public:
  Checker(const Locations& where, Diagnostics* out) : where_(where), out_(out) {}
  void error(const std::string& path, std::string message) { out_->add(where_.at(path, std::move(message))); }

  bool finite(const std::string& path, double v) {
    if (std::isfinite(v)) return true;
    error(path, "must be a finite number");
    return false;
  }
  void positive(const std::string& path, double v) {
    if (!(v > 0)) error(path, "must be greater than 0 (is " + fmt(v) + ")");
  }
  void nonNegative(const std::string& path, double v) {
    if (!(v >= 0)) error(path, "must not be negative (is " + fmt(v) + ")");
  }
  void unit(const std::string& path, double v) {
    if (!(v >= 0 && v <= 1)) error(path, "must be within [0, 1] (is " + fmt(v) + ")");
  }
  void finitePositive(const std::string& path, double v) {
    if (finite(path, v)) positive(path, v);
  }
  void finiteNonNegative(const std::string& path, double v) {
    if (finite(path, v)) nonNegative(path, v);
  }
  static std::string fmt(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
  }

 private:
  const Locations& where_;
  Diagnostics* out_;
};

bool isAsciiAlnum(char ch) { return (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9'); }

// [A-Za-z0-9][A-Za-z0-9_.-]{0,63}, written out (std::regex in GCC 12 draws
// false -Wmaybe-uninitialized warnings from its own headers under ASan).
bool validId(const std::string& id) {
  if (id.empty() || id.size() > 64 || !isAsciiAlnum(id[0])) return false;
  for (const char ch : id)
    if (!isAsciiAlnum(ch) && ch != '_' && ch != '.' && ch != '-') return false;
  return true;
}

void checkId(Checker& c, const std::string& path, const std::string& id, std::string_view what,
             std::set<std::string>& seen) {
  if (id.empty()) {
    c.error(path, std::string(what) + " id is missing");
    return;
  }
  if (!validId(id))
    c.error(path, std::string(what) + " id '" + id +
                      "' must be 1-64 letters, digits, '_', '.' or '-', starting with a letter or digit");
  if (!seen.insert(id).second) c.error(path, "duplicate " + std::string(what) + " id '" + id + "'");
}

void checkCalibration(Checker& c, const std::string& p, const Calibration& cal, bool required) {
  const bool has_intr = cal.has_intrinsics();
  const bool has_yaml = cal.has_opencv_yaml() && !cal.opencv_yaml().empty();
  if (!has_intr && !has_yaml) {
    if (required) c.error(p, "calibration has no intrinsics (give `intrinsics` or `opencv_yaml`)");
  } else if (has_intr && has_yaml) {
    c.error(p + ".opencv_yaml", "give either `intrinsics` or `opencv_yaml`, not both");
  }
  if (has_intr) {
    const auto& in = cal.intrinsics();
    const std::string ip = p + ".intrinsics";
    if (!in.has_fx() || !in.has_fy() || !in.has_cx() || !in.has_cy())
      c.error(ip, "intrinsics need fx, fy, cx and cy");
    c.positive(ip + ".fx", in.fx());
    c.positive(ip + ".fy", in.fy());
    c.finite(ip + ".cx", in.cx());
    c.finite(ip + ".cy", in.cy());
    if (in.has_width() && in.width() > 0 && (in.cx() < 0 || in.cx() > in.width()))
      c.error(ip + ".cx", "principal point x " + Checker::fmt(in.cx()) + " is outside the image width " +
                              std::to_string(in.width()));
    if (in.has_height() && in.height() > 0 && (in.cy() < 0 || in.cy() > in.height()))
      c.error(ip + ".cy", "principal point y " + Checker::fmt(in.cy()) + " is outside the image height " +
                              std::to_string(in.height()));
    const int nd = in.distortion_size();
    if (nd != 0 && nd != 4 && nd != 5 && nd != 8 && nd != 12 && nd != 14)
      c.error(ip + ".distortion", "OpenCV takes 4, 5, 8, 12 or 14 distortion coefficients, not " +
                                      std::to_string(nd));
    for (int i = 0; i < nd; ++i) c.finite(idx(ip + ".distortion", i), in.distortion(i));
  }
  if (!cal.has_extrinsics()) {
    if (required) c.error(p, "calibration has no extrinsics (world pose: rvec or rotation, and tvec)");
    return;
  }
  const auto& ex = cal.extrinsics();
  const std::string ep = p + ".extrinsics";
  const bool has_r = ex.rvec_size() > 0, has_m = ex.rotation_size() > 0;
  if (has_r == has_m) c.error(ep, "give exactly one of rvec (3 values) or rotation (9 values)");
  if (has_r && ex.rvec_size() != 3) c.error(ep + ".rvec", "rvec needs 3 values, has " + std::to_string(ex.rvec_size()));
  if (has_m) {
    if (ex.rotation_size() != 9) {
      c.error(ep + ".rotation", "rotation needs 9 values (3x3 row-major), has " + std::to_string(ex.rotation_size()));
    } else {
      // R must be a rotation: R^T R = I and det R = +1.
      std::array<double, 9> r{};
      for (int i = 0; i < 9; ++i) r[static_cast<std::size_t>(i)] = ex.rotation(i);
      double err = 0;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          double dot = 0;
          for (int k = 0; k < 3; ++k)
            dot += r[static_cast<std::size_t>(k * 3 + i)] * r[static_cast<std::size_t>(k * 3 + j)];
          err = std::max(err, std::abs(dot - (i == j ? 1.0 : 0.0)));
        }
      const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                         r[2] * (r[3] * r[7] - r[4] * r[6]);
      if (!(err < 1e-3) || !(det > 0))
        c.error(ep + ".rotation", "is not a rotation matrix (|R^T R - I| = " + Checker::fmt(err) +
                                      ", det = " + Checker::fmt(det) + ")");
    }
  }
  if (ex.tvec_size() != 3) c.error(ep + ".tvec", "tvec needs 3 values (metres), has " + std::to_string(ex.tvec_size()));
  for (int i = 0; i < ex.rvec_size(); ++i) c.finite(idx(ep + ".rvec", i), ex.rvec(i));
  for (int i = 0; i < ex.tvec_size(); ++i) c.finite(idx(ep + ".tvec", i), ex.tvec(i));
}

void checkCamera(Checker& c, const std::string& p, const Camera& cam, bool require_calibration) {
  switch (cam.source_case()) {
    case Camera::kFile:
      if (cam.file().path().empty()) c.error(p + ".file.path", "video file path is empty");
      break;
    case Camera::kFolder:
      if (cam.folder().path().empty()) c.error(p + ".folder.path", "image folder path is empty");
      c.positive(p + ".folder.fps", cam.folder().fps());
      break;
    case Camera::kCapture:
      if (cam.capture().url().empty()) c.error(p + ".capture.url", "capture url is empty");
      c.positive(p + ".capture.reconnect_initial_s", cam.capture().reconnect_initial_s());
      if (cam.capture().reconnect_max_s() < cam.capture().reconnect_initial_s())
        c.error(p + ".capture.reconnect_max_s", "must not be less than reconnect_initial_s");
      c.positive(p + ".capture.read_timeout_s", cam.capture().read_timeout_s());
      c.finiteNonNegative(p + ".capture.frozen_after_s", cam.capture().frozen_after_s());
      c.finiteNonNegative(p + ".capture.frozen_max_difference", cam.capture().frozen_max_difference());
      break;
    case Camera::kSynthetic:
      if (cam.synthetic().has_fps()) c.positive(p + ".synthetic.fps", cam.synthetic().fps());
      break;
    case Camera::SOURCE_NOT_SET:
      if (cam.enabled()) c.error(p, "camera '" + cam.id() + "' has no source (file, folder, capture or synthetic)");
      break;
  }
  if (cam.encoding() == FRAME_ENCODING_UNSPECIFIED)
    c.error(p + ".encoding", "camera '" + cam.id() +
                                 "': say how its frames travel: FRAME_BGR8 (raw, on its host), FRAME_GRAY8 or "
                                 "FRAME_JPEG (compressed, with jpeg_quality, where frames cross hosts)");
  if (cam.jpeg_quality() < 1 || cam.jpeg_quality() > 100)
    c.error(p + ".jpeg_quality", "must be within 1..100 (is " + std::to_string(cam.jpeg_quality()) + ")");
  if ((cam.resize_width() == 0) != (cam.resize_height() == 0))
    c.error(p + ".resize_width", "give both resize_width and resize_height, or neither");
  if (cam.has_calibration()) {
    checkCalibration(c, p + ".calibration", cam.calibration(), true);
  } else if (require_calibration && cam.enabled()) {
    c.error(p + ".calibration", "camera '" + cam.id() +
                                    "' has no calibration (fusion needs intrinsics and a world pose; "
                                    "set require_calibration: false for a site without 3-D)");
  }
}

// Twice the signed area of a polygon.
double area2(const Zone& z) {
  double a = 0;
  const int n = z.points_size();
  for (int i = 0; i < n; ++i) {
    const auto& p = z.points(i);
    const auto& q = z.points((i + 1) % n);
    a += p.x() * q.y() - q.x() * p.y();
  }
  return a;
}

double cross(const Point2D& o, const Point2D& a, const Point2D& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

bool segmentsCross(const Point2D& a, const Point2D& b, const Point2D& c, const Point2D& d) {
  const double d1 = cross(c, d, a), d2 = cross(c, d, b), d3 = cross(a, b, c), d4 = cross(a, b, d);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

void checkZone(Checker& c, const std::string& p, const Zone& z) {
  const int n = z.points_size();
  if (n < 3) {
    c.error(p + ".points", "zone '" + z.id() + "' needs at least 3 points, has " + std::to_string(n));
    return;
  }
  for (int i = 0; i < n; ++i) {
    c.finite(idx(p + ".points", i) + ".x", z.points(i).x());
    c.finite(idx(p + ".points", i) + ".y", z.points(i).y());
  }
  for (int i = 0; i < n; ++i)
    for (int j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through the closing edge
      if (segmentsCross(z.points(i), z.points((i + 1) % n), z.points(j), z.points((j + 1) % n))) {
        c.error(idx(p + ".points", j), "zone '" + z.id() + "' intersects itself (edge " + std::to_string(i) +
                                           " crosses edge " + std::to_string(j) + ")");
        return;
      }
    }
  // A bow tie has zero signed area too, so this comes after the crossing test.
  if (std::abs(area2(z)) < 1e-6) c.error(p + ".points", "zone '" + z.id() + "' has no area (its points are on one line)");
}

// HH:MM, 00:00 to 23:59.
bool isHhmm(const std::string& s) {
  auto digit = [&](std::size_t i, char max) { return s[i] >= '0' && s[i] <= max; };
  if (s.size() != 5 || s[2] != ':' || !digit(0, '2') || !digit(1, '9') || !digit(3, '5') || !digit(4, '9')) return false;
  return s[0] < '2' || s[1] <= '3';
}

// The console section (console_node, docs/console.md). Files are read when
// the console starts; here, what the file itself says.
void checkConsole(Checker& c, const ConsoleConfig& k) {
  const std::string& addr = k.listen_address();
  in_addr v4{};
  in6_addr v6{};
  const bool is_v4 = inet_pton(AF_INET, addr.c_str(), &v4) == 1;
  const bool is_v6 = !is_v4 && inet_pton(AF_INET6, addr.c_str(), &v6) == 1;
  if (!is_v4 && !is_v6 && addr != "localhost") {
    c.error("console.listen_address", "must be an IPv4 or IPv6 address or 'localhost' (is '" + addr + "')");
  } else if (!isLoopbackAddress(addr) && k.password_file().empty()) {
    c.error("console.listen_address", "'" + addr +
                                          "' is not a loopback address: set console.password_file (without a "
                                          "login the console listens on loopback only)");
  }
  if (k.port() > 65535) c.error("console.port", "must be within 0..65535 (is " + std::to_string(k.port()) + ")");
  if (k.has_password_file() && k.password_file().empty()) c.error("console.password_file", "is empty");
  if (k.has_token_file() && k.token_file().empty()) c.error("console.token_file", "is empty");
  c.positive("console.session_lifetime_s", k.session_lifetime_s());
  if (k.tls_certificate_file().empty() != k.tls_key_file().empty())
    c.error(k.tls_certificate_file().empty() ? "console.tls_key_file" : "console.tls_certificate_file",
            "give both tls_certificate_file and tls_key_file, or neither");
  if (!(k.jpeg_max_fps() > 0 && k.jpeg_max_fps() <= 30))
    c.error("console.jpeg_max_fps", "must be within (0, 30] (is " + Checker::fmt(k.jpeg_max_fps()) + ")");
  if (k.jpeg_quality() < 1 || k.jpeg_quality() > 100)
    c.error("console.jpeg_quality", "must be within 1..100 (is " + std::to_string(k.jpeg_quality()) + ")");
  if (k.has_camera_timeout_s()) c.positive("console.camera_timeout_s", k.camera_timeout_s());
  c.nonNegative("console.path_s", k.path_s());
  if (k.max_viewers() == 0) c.error("console.max_viewers", "must be at least 1");
  for (int i = 0; i < k.expected_nodes_size(); ++i)
    if (k.expected_nodes(i).empty()) c.error(idx("console.expected_nodes", i), "node id is empty");
}

void checkTlsClient(Checker& c, const std::string& p, const config::TlsClient& tls) {
  if (tls.certificate_file().empty() != tls.key_file().empty())
    c.error(p + (tls.certificate_file().empty() ? ".key_file" : ".certificate_file"),
            "give both certificate_file and key_file, or neither");
}

// The host of "scheme://[user[:password]@]host[:port]/...", brackets of an
// IPv6 address taken off.
std::string urlHost(const std::string& url) {
  const auto scheme = url.find("://");
  if (scheme == std::string::npos) return {};
  std::string authority = url.substr(scheme + 3, url.find_first_of("/?#", scheme + 3) - (scheme + 3));
  if (const auto at = authority.rfind('@'); at != std::string::npos) authority.erase(0, at + 1);
  if (!authority.empty() && authority[0] == '[') return authority.substr(1, authority.find(']') - 1);
  return authority.substr(0, authority.find(':'));
}

}  // namespace

bool isLoopbackAddress(const std::string& address) {
  if (address == "localhost") return true;
  in_addr v4{};
  if (inet_pton(AF_INET, address.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, address.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6) != 0;
  return false;
}

void checkAlarmRules(const Site& site, const Locations& where, Diagnostics* errors) {
  Checker c(where, errors);
  std::set<std::string> cam_ids, zone_ids, wire_ids, rule_ids;
  for (const auto& cam : site.cameras()) cam_ids.insert(cam.id());
  for (int i = 0; i < site.zones_size(); ++i) {
    const std::string p = idx("zones", i);
    checkId(c, p + ".id", site.zones(i).id(), "zone", zone_ids);
    checkZone(c, p, site.zones(i));
  }
  for (int i = 0; i < site.tripwires_size(); ++i) {
    const std::string p = idx("tripwires", i);
    const auto& w = site.tripwires(i);
    checkId(c, p + ".id", w.id(), "tripwire", wire_ids);
    if (!w.has_a() || !w.has_b()) {
      c.error(p, "tripwire '" + w.id() + "' needs both ends a and b");
      continue;
    }
    // Every end is checked, so each bad coordinate has its own message.
    const bool ends[] = {c.finite(p + ".a.x", w.a().x()), c.finite(p + ".a.y", w.a().y()),
                         c.finite(p + ".b.x", w.b().x()), c.finite(p + ".b.y", w.b().y())};
    if (std::all_of(std::begin(ends), std::end(ends), [](bool e) { return e; }) && std::hypot(w.a().x() - w.b().x(), w.a().y() - w.b().y()) < 1e-6)
      c.error(p + ".b", "tripwire '" + w.id() + "' has both ends at the same place");
  }
  for (int i = 0; i < site.rules_size(); ++i) {
    const std::string p = idx("rules", i);
    const auto& r = site.rules(i);
    checkId(c, p + ".id", r.id(), "rule", rule_ids);
    if (!r.has_kind()) {
      c.error(p + ".kind", "rule '" + r.id() + "' has no kind");
      continue;
    }
    const bool zone_rule = r.kind() == RULE_ZONE_INTRUSION || r.kind() == RULE_LOITERING ||
                           r.kind() == RULE_CROWDING || r.kind() == RULE_TARGET_LOST;
    if (zone_rule) {
      if (r.zone().empty()) c.error(p + ".zone", "rule '" + r.id() + "' needs a zone");
      else if (!zone_ids.count(r.zone())) c.error(p + ".zone", "unknown zone '" + r.zone() + "'");
    } else if (r.has_zone() && !r.zone().empty() && !zone_ids.count(r.zone())) {
      c.error(p + ".zone", "unknown zone '" + r.zone() + "'");
    }
    if (r.kind() == RULE_TRIPWIRE) {
      if (r.tripwire().empty()) c.error(p + ".tripwire", "rule '" + r.id() + "' needs a tripwire");
      else if (!wire_ids.count(r.tripwire())) c.error(p + ".tripwire", "unknown tripwire '" + r.tripwire() + "'");
    }
    if (r.kind() == RULE_CAMERA_HEALTH && !r.camera().empty() && !cam_ids.count(r.camera()))
      c.error(p + ".camera", "unknown camera '" + r.camera() + "'");
    // A kind's own setting is checked on the rules of that kind, which use
    // it (rules.proto); the others on every rule. Every number must be
    // finite: the alarm core counts durations in ns, and an infinite speed or
    // hysteresis is no threshold.
    switch (r.kind()) {
      case RULE_LOITERING: c.finitePositive(p + ".dwell_s", r.dwell_s()); break;
      case RULE_SPEED: c.finitePositive(p + ".speed_mps", r.speed_mps()); break;
      case RULE_CAMERA_HEALTH: c.finitePositive(p + ".timeout_s", r.timeout_s()); break;
      default: break;
    }
    c.finiteNonNegative(p + ".debounce_s", r.debounce_s());
    c.finiteNonNegative(p + ".cooldown_s", r.cooldown_s());
    if (r.kind() != RULE_CROWDING) {
      c.finiteNonNegative(p + ".hysteresis", r.hysteresis());
    } else if (!(r.hysteresis() >= 0 && r.hysteresis() <= 1)) {
      // The crowd ends at or below max_count * (1 - hysteresis): with more than 1 it never would.
      c.error(p + ".hysteresis", "a crowding rule's hysteresis is a fraction of max_count, within [0, 1] (is " +
                                     Checker::fmt(r.hysteresis()) + ")");
    }
    if (r.severity() != "info" && r.severity() != "warning" && r.severity() != "critical")
      c.error(p + ".severity", "must be info, warning or critical (is '" + r.severity() + "')");
    for (int k = 0; k < r.schedule_size(); ++k) {
      const std::string sp = idx(p + ".schedule", k);
      const auto& s = r.schedule(k);
      if (!isHhmm(s.start())) c.error(sp + ".start", "must be HH:MM (is '" + s.start() + "')");
      if (!isHhmm(s.end())) c.error(sp + ".end", "must be HH:MM (is '" + s.end() + "')");
      for (int d = 0; d < s.weekdays_size(); ++d)
        if (s.weekdays(d) > 6) c.error(idx(sp + ".weekdays", d), "weekday must be 0 (Sunday) .. 6");
    }
  }
}

// A sink's outbox (rules.proto, SinkOutbox); the folder itself is opened,
// and refused with its reason, when the alarm node starts.
void checkSinkOutbox(Checker& c, const std::string& p, const Sink& s, std::set<std::string>& dirs) {
  if (!s.has_outbox()) return;
  const std::string o = p + ".outbox";
  if (s.kind_case() == Sink::kLog) {
    c.error(o, "a log sink has no outbox (it writes to the node's log at once)");
    return;
  }
  const SinkOutbox& ob = s.outbox();
  if (ob.max_bytes() < 4096) c.error(o + ".max_bytes", "must be at least 4096 (is " + std::to_string(ob.max_bytes()) + ")");
  c.finiteNonNegative(o + ".max_age_s", ob.max_age_s());
  c.finitePositive(o + ".retry_s", ob.retry_s());
  c.finitePositive(o + ".retry_max_s", ob.retry_max_s());
  if (ob.retry_max_s() < ob.retry_s())
    c.error(o + ".retry_max_s", "must be at least retry_s (" + Checker::fmt(ob.retry_s()) + ")");
  if (!ob.dir().empty() && !dirs.insert(ob.dir()).second)
    c.error(o + ".dir", "'" + ob.dir() + "' is another sink's outbox too");
}

void checkSite(const Site& site, const Locations& where, Diagnostics* errors) {
  Checker c(where, errors);
  std::set<std::string> cam_ids, sink_ids, outbox_dirs;

  if (site.has_area_min_x() || site.has_area_max_x()) {
    if (!(site.area_max_x() > site.area_min_x())) c.error("area_max_x", "must be greater than area_min_x");
    if (!(site.area_max_y() > site.area_min_y())) c.error("area_max_y", "must be greater than area_min_y");
  }
  if (site.cameras_size() == 0) c.error("cameras", "the site has no camera");
  for (int i = 0; i < site.cameras_size(); ++i) {
    const std::string p = idx("cameras", i);
    checkId(c, p + ".id", site.cameras(i).id(), "camera", cam_ids);
    checkCamera(c, p, site.cameras(i), site.require_calibration());
  }

  // Tracker and fusion settings are checked by their cores
  // (tracker::checkConfig, fusion::Fusion::create), which own those rules;
  // the nodes refuse a bad value at start naming the field.

  checkAlarmRules(site, where, errors);

  std::set<std::string> rule_ids;
  for (const auto& r : site.rules())
    if (!r.id().empty()) rule_ids.insert(r.id());
  for (int i = 0; i < site.sinks_size(); ++i) {
    const std::string p = idx("sinks", i);
    const auto& s = site.sinks(i);
    if (s.has_id()) checkId(c, p + ".id", s.id(), "sink", sink_ids);
    switch (s.kind_case()) {
      case Sink::kLog: break;
      case Sink::kJsonl:
        if (s.jsonl().path().empty()) c.error(p + ".jsonl.path", "JSON-lines sink needs a path");
        break;
      case Sink::kWebhook: {
        const auto& w = s.webhook();
        const bool https = w.url().rfind("https://", 0) == 0;
        if (w.url().rfind("http://", 0) != 0 && !https)
          c.error(p + ".webhook.url", "webhook url must start with http:// or https:// (is '" + maskCredentials(w.url()) + "')");
        c.positive(p + ".webhook.timeout_s", w.timeout_s());
        if (w.has_tls() && !https) c.error(p + ".webhook.tls", "TLS settings need an https:// url");
        checkTlsClient(c, p + ".webhook.tls", w.tls());
        // A bearer token or a password sent in clear is a password given away.
        if (!w.auth_header_file().empty() && !https && !isLoopbackAddress(urlHost(w.url())))
          c.error(p + ".webhook.auth_header_file",
                  "would be sent in clear to '" + urlHost(w.url()) + "': use an https:// url");
        if (maskCredentials(w.url()) != w.url())
          c.error(p + ".webhook.url", "holds a password: put it in auth_header_file instead");
        break;
      }
      case Sink::kMqtt: {
        const auto& m = s.mqtt();
        if (m.port() < 1 || m.port() > 65535) c.error(p + ".mqtt.port", "must be within 1..65535");
        if (m.qos() > 2) c.error(p + ".mqtt.qos", "MQTT QoS is 0, 1 or 2");
        if (m.username().empty() != m.password_file().empty())
          c.error(p + (m.username().empty() ? ".mqtt.password_file" : ".mqtt.username"),
                  "give both username and password_file, or neither");
        checkTlsClient(c, p + ".mqtt.tls", m.tls());
        if (!m.password_file().empty() && !m.has_tls() && !isLoopbackAddress(m.host()))
          c.error(p + ".mqtt.password_file",
                  "would be sent in clear to '" + m.host() + "': set mqtt.tls (the broker's TLS port)");
        break;
      }
      case Sink::kCommand:
        if (s.command().argv_size() == 0) c.error(p + ".command.argv", "command sink needs a program (argv)");
        c.positive(p + ".command.timeout_s", s.command().timeout_s());
        break;
      case Sink::KIND_NOT_SET:
        c.error(p, "sink has no kind (log, jsonl, webhook, mqtt or command)");
        break;
    }
    if (s.queue_size() == 0) c.error(p + ".queue_size", "must be at least 1");
    checkSinkOutbox(c, p, s, outbox_dirs);
    for (int k = 0; k < s.rules_size(); ++k)
      if (!rule_ids.count(s.rules(k))) c.error(idx(p + ".rules", k), "unknown rule '" + s.rules(k) + "'");
  }
  const auto& d = site.dds();
  if (d.vendor() != "fastdds" && d.vendor() != "cyclonedds")
    c.error("dds.vendor", "must be fastdds or cyclonedds (is '" + d.vendor() + "')");
  if (d.domain_id() > 232) c.error("dds.domain_id", "DDS domain id must be within 0..232 (is " + std::to_string(d.domain_id()) + ")");
  c.positive("status_period_s", site.status_period_s());
  if (!(site.max_clock_ahead_s() > 0 && site.max_clock_ahead_s() <= 10))
    c.error("max_clock_ahead_s", "must be within (0, 10] seconds (is " + Checker::fmt(site.max_clock_ahead_s()) + ")");
  checkConsole(c, site.console());
}

}  // namespace panoptes::config
