// What the alarm node refuses before the engine sees it (intake.hpp).
#include "panoptes/alarm/intake.hpp"

#include <algorithm>

#include "panoptes/common/clock_ahead.hpp"

namespace panoptes::alarm {

std::string StepGate::admit(std::int64_t time_ns, std::int64_t now_ns) {
  std::string why = aheadOf(time_ns, now_ns, max_ahead_s_, "step time");
  if (!why.empty()) {
    ++refusals_["targets3d_ahead"];
    return why;
  }
  if (time_ns < last_ns_) {
    ++refusals_["targets3d_behind"];
    return "step time " + std::to_string(toSeconds(last_ns_ - time_ns)) + " s before the last step";
  }
  last_ns_ = time_ns;
  return {};
}

CameraReports::CameraReports(const config::Site& site, double max_clock_ahead_s, double hold_s)
    : max_ahead_s_(max_clock_ahead_s), holders_(fromSeconds(hold_s)) {
  for (const auto& c : site.cameras()) cameras_.insert(c.id());
}

std::string CameraReports::refuse(const char* reason, std::string why) {
  ++refusals_[reason];
  return why;
}

bool CameraReports::take(const CameraStatus& s, std::int64_t now_ns, std::string* why) {
  std::string refused;
  const bool seen = [&] {
    if (s.role != "camera" || s.camera_id.empty()) return false;  // says nothing of a camera
    if (s.key != s.node_id) {
      refused = refuse("status_key", "status of node '" + s.node_id + "' under the key '" + s.key + "'");
      return false;
    }
    if (!cameras_.count(s.camera_id)) {
      refused = refuse("status_camera", "status for camera '" + s.camera_id + "', which the site does not name");
      return false;
    }
    if (std::string ahead = aheadOf(s.time_ns, now_ns, max_ahead_s_, "status time"); !ahead.empty()) {
      refused = refuse("status_ahead", std::move(ahead));
      return false;
    }
    if (!holders_.admit(s.camera_id, s.writer, now_ns, s.stopping)) {
      refused = refuse("status_writer", "status for camera '" + s.camera_id +
                                            "' from another writer than the one that holds it");
      return false;
    }
    if (!s.running) return false;
    // Frames stopped while the status goes on: not seen. None sent yet
    // (frames 0): its source has not started, not silent.
    const bool delivered = !s.frames || *s.frames > 0;
    if (s.fps && !(*s.fps > 0) && delivered) return false;
    auto& t = seen_[s.camera_id];
    t = std::max(t, s.time_ns);
    return true;
  }();
  if (why) *why = std::move(refused);
  return seen;
}

std::vector<CameraSeen> CameraReports::seen() const {
  std::vector<CameraSeen> out;
  for (const auto& [id, t] : seen_) out.push_back({id, t});
  return out;
}

}  // namespace panoptes::alarm
