// Checks of parsed payloads: what protobuf cannot tell (a frame whose
// declared size disagrees with its bytes, a coordinate that is NaN).
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <google/protobuf/message.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

#include <spdlog/spdlog.h>

namespace panoptes::bus {

namespace {

constexpr std::uint32_t kMaxSide = 16384;  // pixels; larger is a lie, not a camera

std::string checkFrame(const msg::Frame& f) {
  if (f.camera_id().empty()) return "frame has no camera_id";
  if (f.width() == 0 || f.height() == 0 || f.width() > kMaxSide || f.height() > kMaxSide)
    return "frame size " + std::to_string(f.width()) + "x" + std::to_string(f.height()) + " is not plausible";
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
bool finite(const msg::Point3& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

std::string checkTracks(const msg::Tracks2D& t) {
  if (t.camera_id().empty()) return "tracks2d has no camera_id";
  for (int i = 0; i < t.tracks_size(); ++i)
    if (!finite(t.tracks(i).box()) || !std::isfinite(t.tracks(i).score()))
      return "track " + std::to_string(i) + " has a non-finite or negative box or score";
  return {};
}

std::string checkTargets(const msg::Targets3D& t) {
  if (t.time_ns() <= 0) return "Targets3D has no step time";
  for (int i = 0; i < t.targets_size(); ++i) {
    const auto& x = t.targets(i);
    if (!finite(x.position()) || !finite(x.velocity())) return "target " + std::to_string(i) + " has a non-finite position or velocity";
    if (x.covariance_size() != 0 && x.covariance_size() != 9)
      return "target " + std::to_string(i) + " covariance has " + std::to_string(x.covariance_size()) + " values, not 9";
  }
  return {};
}

std::string checkAlarm(const msg::Alarm& a) {
  if (a.alarm_id().empty()) return "alarm has no alarm_id";
  if (!finite(a.where())) return "alarm position is not finite";
  return {};
}

}  // namespace

std::string checkPayload(const google::protobuf::Message& m) {
  if (auto* f = dynamic_cast<const msg::Frame*>(&m)) return checkFrame(*f);
  if (auto* t = dynamic_cast<const msg::Tracks2D*>(&m)) return checkTracks(*t);
  if (auto* t = dynamic_cast<const msg::Targets3D*>(&m)) return checkTargets(*t);
  if (auto* a = dynamic_cast<const msg::Alarm*>(&m)) return checkAlarm(*a);
  if (auto* s = dynamic_cast<const msg::NodeStatus*>(&m)) return s->node_id().empty() ? "status has no node_id" : "";
  return {};
}

void reportMalformed(std::string_view topic, std::string_view key, std::uint64_t count, std::string_view why) {
  if (count <= 5 || count % 100 == 0)
    spdlog::warn("malformed sample #{} on {} (key '{}'): {}{}", count, topic, key, why,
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
