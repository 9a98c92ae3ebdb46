// Checks of parsed payloads: what protobuf cannot tell (a frame whose
// declared size disagrees with its bytes, a coordinate that is NaN).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>
#include <vector>

#include <google/protobuf/message.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/appearance/bins.hpp"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

#include <spdlog/spdlog.h>

namespace panoptes::bus {

namespace {

// What a camera can be: a side up to 16384 pixels, and at most 8K UHD's
// pixels (7680 x 4320: 100 MB as BGR8), so that no declared size makes a
// receiver allocate gigabytes.
constexpr std::uint32_t kMaxSide = 16384;
constexpr std::uint64_t kMaxPixels = 7680ull * 4320ull;
// Counts a real site stays far below: a frame's tracks, a step's targets,
// an alarm's targets, a status's topics and metrics. More is an attack on
// the receiver's O(n^2) steps and memory, not a crowd.
constexpr int kMaxTracks = 1024;
constexpr int kMaxTargets = 4096;
constexpr int kMaxCamerasPerTarget = 64;
constexpr int kMaxAlarmTargets = 256;
constexpr int kMaxStatusEntries = 256;
constexpr std::size_t kMaxTextBytes = 4096;  // a message, a detail, a comment
// A histogram bin or weight: within 0..1, with room for rounding.
constexpr float kMaxFraction = 1.0001f;

std::string quoted(std::string_view s) { return "'" + printable(s.substr(0, 80)) + (s.size() > 80 ? "...'" : "'"); }

// An id field: `what` names it in the reason.
std::string checkIdField(std::string_view what, std::string_view id, bool may_be_empty = false) {
  if (id.empty() && may_be_empty) return {};
  if (!plainId(id)) return std::string(what) + " " + quoted(id) + " is not a plain id (1-128 of A-Z a-z 0-9 _ . : / @ + -)";
  return {};
}

// Free text for humans: bounded, and no control characters but tab and
// newline (\n only where `newlines`), so it cannot forge a log line.
std::string checkText(std::string_view what, std::string_view text, bool newlines = false) {
  if (text.size() > kMaxTextBytes)
    return std::string(what) + " is " + std::to_string(text.size()) + " bytes (at most " + std::to_string(kMaxTextBytes) + ")";
  for (unsigned char c : text)
    if ((c < 0x20 && c != '\t' && !(newlines && c == '\n')) || c == 0x7f)
      return std::string(what) + " holds a control character (" + std::to_string(static_cast<int>(c)) + ")";
  return {};
}

std::string checkFrame(const msg::Frame& f) {
  if (f.camera_id().empty()) return "frame has no camera_id";
  if (auto why = checkIdField("frame camera_id", f.camera_id()); !why.empty()) return why;
  if (f.width() == 0 || f.height() == 0 || f.width() > kMaxSide || f.height() > kMaxSide ||
      static_cast<std::uint64_t>(f.width()) * f.height() > kMaxPixels)
    return "frame size " + std::to_string(f.width()) + "x" + std::to_string(f.height()) +
           " is not plausible (at most " + std::to_string(kMaxSide) + " a side and " + std::to_string(kMaxPixels) +
           " pixels)";
  std::uint64_t channels = 0;
  switch (f.encoding()) {
    case msg::BGR8: channels = 3; break;
    case msg::GRAY8: channels = 1; break;
    case msg::JPEG:
      if (f.data().size() < 4 || static_cast<unsigned char>(f.data()[0]) != 0xFF ||
          static_cast<unsigned char>(f.data()[1]) != 0xD8)
        return "JPEG frame does not start with a JPEG marker (" + std::to_string(f.data().size()) + " bytes)";
      return {};
    default:
      return "frame encoding " + std::to_string(static_cast<int>(f.encoding())) + " is unknown";
  }
  const std::uint64_t row = f.width() * channels;
  const std::uint64_t step = f.step() == 0 ? row : f.step();
  if (step < row) return "frame step " + std::to_string(step) + " is less than a row (" + std::to_string(row) + " bytes)";
  const std::uint64_t need = step * (f.height() - 1) + row;
  if (f.data().size() < need || f.data().size() > step * f.height())
    return "frame says " + std::to_string(f.width()) + "x" + std::to_string(f.height()) + " with step " +
           std::to_string(step) + " (" + std::to_string(need) + " bytes) but carries " +
           std::to_string(f.data().size()) + " bytes";
  return {};
}

bool finite(const msg::Box2& b) {
  return std::isfinite(b.x()) && std::isfinite(b.y()) && std::isfinite(b.w()) && std::isfinite(b.h()) &&
         b.w() >= 0 && b.h() >= 0;
}
bool finite(const msg::Point2& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }
bool finite(const msg::Point3& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

// Ranges no site reaches, so that what a receiver computes from a field
// (a cast to nanoseconds, a grid cell, a projection) stays defined: image
// coordinates within a million pixels, speeds in the image within ten
// million pixels a second, ground coordinates within 1,000 km, ground
// speeds within 10 km/s, durations within a day.
constexpr double kMaxPixelCoord = 1e6;
constexpr double kMaxPixelSpeed = 1e7;
constexpr double kMaxGroundM = 1e6;
constexpr double kMaxGroundSpeed = 1e4;
constexpr double kMaxDurationS = 86400;
bool within(double v, double bound) { return std::isfinite(v) && std::fabs(v) <= bound; }
bool within(const msg::Point2& p, double bound) { return within(p.x(), bound) && within(p.y(), bound); }
bool within(const msg::Point3& p, double bound) {
  return within(p.x(), bound) && within(p.y(), bound) && within(p.z(), bound);
}
bool within(const msg::Box2& b, double bound) {
  return finite(b) && within(b.x(), bound) && within(b.y(), bound) && within(b.w(), bound) && within(b.h(), bound);
}

std::string checkAppearance(const msg::Appearance& a) {
  for (const auto* part : {&a.upper(), &a.lower()}) {
    if (!part->empty() && part->size() != static_cast<int>(appearance::kBins))
      return "appearance has " + std::to_string(part->size()) + " bins, not " + std::to_string(appearance::kBins);
    for (float v : *part)
      if (!std::isfinite(v) || v < 0 || v > kMaxFraction) return "appearance bin is not within 0..1";
  }
  if (!std::isfinite(a.weight()) || a.weight() < 0 || a.weight() > kMaxFraction)
    return "appearance weight is not within 0..1";
  return {};
}

// One track: "" or why it is bad (it is dropped from its message).
std::string checkTrack(const msg::Track2D& x) {
  if (!finite(x.box()) || !std::isfinite(x.score())) return "a non-finite or negative box or score";
  if (!finite(x.foot()) || !finite(x.velocity()) || !std::isfinite(x.coast_s()) || x.coast_s() < 0)
    return "a non-finite foot, velocity or coast time";
  if (!within(x.box(), kMaxPixelCoord) || !within(x.foot(), kMaxPixelCoord) || !within(x.velocity(), kMaxPixelSpeed) ||
      x.coast_s() > kMaxDurationS)
    return "a box, foot, velocity or coast time out of any image's range";
  return checkAppearance(x.appearance());
}

std::string checkTracks(const msg::Tracks2D& t) {
  if (t.camera_id().empty()) return "tracks2d has no camera_id";
  if (auto why = checkIdField("tracks2d camera_id", t.camera_id()); !why.empty()) return why;
  if (auto why = checkIdField("tracks2d tracker_id", t.tracker_id(), true); !why.empty()) return why;
  if (t.width() > kMaxSide || t.height() > kMaxSide) return "tracks2d image size is not plausible";
  if (t.tracks_size() > kMaxTracks)
    return "tracks2d has " + std::to_string(t.tracks_size()) + " tracks (at most " + std::to_string(kMaxTracks) + ")";
  for (int i = 0; i < t.tracks_size(); ++i)
    if (auto why = checkTrack(t.tracks(i)); !why.empty()) return "track " + std::to_string(i) + ": " + why;
  return {};
}

// One target: "" or why it is bad (it is dropped from its message).
std::string checkTarget(const msg::Target3D& x) {
  if (!finite(x.position()) || !finite(x.velocity())) return "a non-finite position or velocity";
  if (!within(x.position(), kMaxGroundM) || !within(x.velocity(), kMaxGroundSpeed))
    return "a position or velocity out of any site's range";
  if (x.covariance_size() != 0 && x.covariance_size() != 9)
    return "covariance has " + std::to_string(x.covariance_size()) + " values, not 9";
  for (double v : x.covariance())
    if (!std::isfinite(v)) return "covariance is not finite";
  if (!std::isfinite(x.height_m()) || !std::isfinite(x.residual_px())) return "height or residual is not finite";
  if (x.height_m() < 0 || x.residual_px() < 0 || x.first_seen_ns() < 0) return "a negative height, residual or first_seen_ns";
  if (x.cameras_size() > kMaxCamerasPerTarget || x.tracks_size() > kMaxCamerasPerTarget)
    return "names " + std::to_string(std::max(x.cameras_size(), x.tracks_size())) + " cameras or tracks";
  for (const auto& c : x.cameras())
    if (auto why = checkIdField("camera", c); !why.empty()) return why;
  for (const auto& r : x.tracks()) {
    if (auto why = checkIdField("track camera", r.camera_id()); !why.empty()) return why;
    if (!std::isfinite(r.reprojection_error_px())) return "track reprojection error is not finite";
  }
  return {};
}

// One camera timing: "" or why it is bad (it is dropped from its message).
std::string checkTiming(const msg::CameraTiming& c) {
  if (auto why = checkIdField("Targets3D camera timing id", c.camera_id()); !why.empty()) return why;
  if (!within(c.lag_ms(), kMaxDurationS * 1e3) || !within(c.skew_ms(), kMaxDurationS * 1e3))
    return "lag_ms or skew_ms is not finite within a day";
  return {};
}

std::string checkTargets(const msg::Targets3D& t) {
  if (t.time_ns() <= 0) return "Targets3D has no step time";
  if (t.targets_size() > kMaxTargets)
    return "Targets3D has " + std::to_string(t.targets_size()) + " targets (at most " + std::to_string(kMaxTargets) + ")";
  if (t.cameras_size() > kMaxStatusEntries) return "Targets3D has " + std::to_string(t.cameras_size()) + " camera timings";
  for (int i = 0; i < t.cameras_size(); ++i)
    if (auto why = checkTiming(t.cameras(i)); !why.empty()) return "camera timing " + std::to_string(i) + ": " + why;
  for (int i = 0; i < t.targets_size(); ++i)
    if (auto why = checkTarget(t.targets(i)); !why.empty()) return "target " + std::to_string(i) + ": " + why;
  return {};
}

// Removes the elements of `list` that `bad` names, keeping the others in
// order; returns how many went, the first one's reason in `first`.
template <class List, class Check>
int dropBad(List* list, std::string_view what, Check bad, std::string* first) {
  int kept = 0, dropped = 0;
  for (int i = 0; i < list->size(); ++i) {
    if (auto why = bad(list->Get(i)); !why.empty()) {
      if (dropped++ == 0 && first) *first = std::string(what) + " " + std::to_string(i) + ": " + why;
      continue;
    }
    if (kept != i) list->SwapElements(kept, i);
    ++kept;
  }
  while (list->size() > kept) list->RemoveLast();
  return dropped;
}

std::string checkAlarm(const msg::Alarm& a) {
  if (a.alarm_id().empty()) return "alarm has no alarm_id";
  if (auto why = checkIdField("alarm_id", a.alarm_id()); !why.empty()) return why;
  if (auto why = checkIdField("alarm rule_id", a.rule_id(), true); !why.empty()) return why;
  if (auto why = checkIdField("alarm rule_kind", a.rule_kind(), true); !why.empty()) return why;
  if (auto why = checkIdField("alarm zone_id", a.zone_id(), true); !why.empty()) return why;
  if (!finite(a.where())) return "alarm position is not finite";
  if (a.target_ids_size() > kMaxAlarmTargets) return "alarm names " + std::to_string(a.target_ids_size()) + " targets";
  if (auto why = checkText("alarm message", a.message()); !why.empty()) return why;
  const auto& e = a.evidence();
  if (e.cameras_size() > kMaxCamerasPerTarget) return "alarm evidence names " + std::to_string(e.cameras_size()) + " cameras";
  for (const auto& c : e.cameras())
    if (auto why = checkIdField("alarm evidence camera", c); !why.empty()) return why;
  if (auto why = checkIdField("alarm snapshot camera", e.snapshot_camera(), true); !why.empty()) return why;
  if (auto why = checkIdField("alarm direction", e.direction(), true); !why.empty()) return why;
  if (!std::isfinite(e.value()) || !std::isfinite(e.threshold())) return "alarm evidence value is not finite";
  for (const auto& p : e.path())
    if (!finite(p)) return "alarm evidence path is not finite";
  return {};
}

std::string checkAck(const msg::AlarmAck& a) {
  if (auto why = checkIdField("ack_id", a.ack_id()); !why.empty()) return why;
  if (auto why = checkIdField("ack alarm_id", a.alarm_id()); !why.empty()) return why;
  if (auto why = checkIdField("ack console_id", a.console_id(), true); !why.empty()) return why;
  if (auto why = checkText("ack user", a.user()); !why.empty()) return why;
  return checkText("ack comment", a.comment(), true);
}

std::string checkStatus(const msg::NodeStatus& s) {
  if (s.node_id().empty()) return "status has no node_id";
  if (auto why = checkIdField("status node_id", s.node_id()); !why.empty()) return why;
  if (auto why = checkIdField("status camera_id", s.camera_id(), true); !why.empty()) return why;
  if (auto why = checkIdField("status role", s.role(), true); !why.empty()) return why;
  if (auto why = checkText("status detail", s.detail()); !why.empty()) return why;
  if (auto why = checkText("status host", s.host()); !why.empty()) return why;
  if (s.topics_size() > kMaxStatusEntries || static_cast<int>(s.metrics_size()) > kMaxStatusEntries)
    return "status has " + std::to_string(s.topics_size()) + " topics and " + std::to_string(s.metrics_size()) +
           " metrics (at most " + std::to_string(kMaxStatusEntries) + " each)";
  // A map's order is not its bytes' order (protobuf randomises it per
  // instance): of the bad names, the reason names the least, so the same
  // bytes always give the same reason.
  const std::string* bad = nullptr;
  for (const auto& [name, value] : s.metrics())
    if (!plainId(name) && (bad == nullptr || name < *bad)) bad = &name;
  if (bad != nullptr) return checkIdField("status metric name", *bad);
  if (!std::isfinite(s.cpu_percent()) || !std::isfinite(s.latency_p50_ms()) || !std::isfinite(s.latency_p99_ms()))
    return "status figures are not finite";
  return {};
}

}  // namespace

bool plainId(std::string_view id) {
  if (id.empty() || id.size() > 128) return false;
  for (unsigned char c : id)
    if (!(std::isalnum(c) || c == '_' || c == '.' || c == ':' || c == '/' || c == '@' || c == '+' || c == '-'))
      return false;
  return true;
}

std::string printable(std::string_view s, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(s.size(), max_bytes));
  static const char* hex = "0123456789abcdef";
  for (unsigned char c : s) {
    const bool plain = c >= 0x20 && c < 0x7f && c != '\\';
    if (out.size() + (plain ? 1 : 4) > max_bytes) break;
    if (plain) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

int dropBadElements(google::protobuf::Message* m, std::string* first) {
  // A count past its bound is an attack on the message, refused whole.
  if (auto* t = dynamic_cast<msg::Tracks2D*>(m); t && t->tracks_size() <= kMaxTracks)
    return dropBad(t->mutable_tracks(), "track", checkTrack, first);
  if (auto* t = dynamic_cast<msg::Targets3D*>(m); t && t->targets_size() <= kMaxTargets &&
                                                   t->cameras_size() <= kMaxStatusEntries) {
    std::string first_timing;
    const int timings = dropBad(t->mutable_cameras(), "camera timing", checkTiming, &first_timing);
    const int targets = dropBad(t->mutable_targets(), "target", checkTarget, first);
    if (first && first->empty()) *first = first_timing;
    return timings + targets;
  }
  return 0;
}

std::string checkPayload(const google::protobuf::Message& m) {
  if (auto* f = dynamic_cast<const msg::Frame*>(&m)) return checkFrame(*f);
  if (auto* t = dynamic_cast<const msg::Tracks2D*>(&m)) return checkTracks(*t);
  if (auto* t = dynamic_cast<const msg::Targets3D*>(&m)) return checkTargets(*t);
  if (auto* a = dynamic_cast<const msg::Alarm*>(&m)) return checkAlarm(*a);
  if (auto* a = dynamic_cast<const msg::AlarmAck*>(&m)) return checkAck(*a);
  if (auto* s = dynamic_cast<const msg::NodeStatus*>(&m)) return checkStatus(*s);
  return {};
}

void reportMalformed(std::string_view topic, std::string_view key, std::uint64_t count, std::string_view why) {
  if (count <= 5 || count % 100 == 0)
    spdlog::warn("malformed sample #{} on {} (key '{}'): {}{}", count, topic, printable(key.substr(0, 128)), why,
                 count == 5 ? " (further ones logged every 100th)" : "");
}

std::int64_t wallNs() { return panoptes::wallNs(); }

std::uint64_t SequenceTracker::observe(std::string_view key, std::uint64_t writer, std::uint64_t seq, bool* restarted,
                                       std::int64_t now_ns) {
  if (restarted) *restarted = false;
  if (now_ns < 0) now_ns = panoptes::steadyNs();
  if (now_ns >= next_prune_ns_ || last_.size() >= max_entries_) prune(now_ns);
  auto [it, first] = last_.try_emplace({std::string(key), writer}, Entry{seq, now_ns});
  if (first) return 0;  // the first sample seen of a key from this writer: what came before is not ours to count
  std::uint64_t gap = 0;
  if (seq > it->second.seq) {
    gap = seq - it->second.seq - 1;
  } else if (restarted) {
    *restarted = true;
  }
  it->second = {seq, now_ns};
  return gap;
}

// Once a second (and whenever full): what was silent too long goes; if
// still full, the longest silent go until there is room for one more.
void SequenceTracker::prune(std::int64_t now_ns) {
  next_prune_ns_ = now_ns + 1'000'000'000;
  std::erase_if(last_, [&](const auto& e) { return now_ns - e.second.seen_ns > forget_after_ns_; });
  if (last_.size() < max_entries_) return;
  std::vector<std::int64_t> seen;
  seen.reserve(last_.size());
  for (const auto& e : last_) seen.push_back(e.second.seen_ns);
  const std::size_t drop = last_.size() - max_entries_ + 1;
  std::nth_element(seen.begin(), seen.begin() + static_cast<std::ptrdiff_t>(drop - 1), seen.end());
  const std::int64_t cutoff = seen[drop - 1];
  std::size_t dropped = 0;
  for (auto it = last_.begin(); it != last_.end() && dropped < drop;) {
    if (it->second.seen_ns <= cutoff) {
      it = last_.erase(it);
      ++dropped;
    } else {
      ++it;
    }
  }
}

void SequenceTracker::forget(std::string_view key) {
  auto it = last_.lower_bound({std::string(key), 0});
  while (it != last_.end() && it->first.first == key) it = last_.erase(it);
}

}  // namespace panoptes::bus
