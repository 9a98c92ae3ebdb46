#include "panoptes/fusion/time_alignment.hpp"

#include <algorithm>
#include <cstdlib>

namespace panoptes::fusion {

void CameraBuffer::add(CameraTracks frame) {
  const Nanos t = frame.capture_time_ns;
  auto at = std::lower_bound(frames_.begin(), frames_.end(), t,
                             [](const CameraTracks& f, Nanos v) { return f.capture_time_ns < v; });
  if (at != frames_.end() && at->capture_time_ns == t)
    *at = std::move(frame);
  else
    frames_.insert(at, std::move(frame));
}

const CameraTracks* CameraBuffer::nearest(Nanos step_ns, Nanos window_ns, CameraTiming* timing) const {
  timing->camera_id = camera_id_;
  timing->used = false;
  timing->skew_ms = 0;
  timing->lag_ms = frames_.empty() ? 0 : static_cast<double>(step_ns - frames_.back().capture_time_ns) * 1e-6;
  const CameraTracks* best = nullptr;
  Nanos best_gap = 0;
  // Frames are few (window / frame period), a linear scan from the back is
  // cheaper than a search.
  for (auto it = frames_.rbegin(); it != frames_.rend(); ++it) {
    const Nanos gap = std::llabs(it->capture_time_ns - step_ns);
    if (best == nullptr || gap < best_gap) {
      best = &*it;
      best_gap = gap;
    }
    if (it->capture_time_ns < step_ns - window_ns) break;
  }
  if (best == nullptr || best_gap > window_ns) return nullptr;
  timing->used = true;
  timing->skew_ms = static_cast<double>(best->capture_time_ns - step_ns) * 1e-6;
  return best;
}

bool CameraBuffer::silent(Nanos step_ns, Nanos timeout_ns) const {
  return frames_.empty() || frames_.back().capture_time_ns < step_ns - timeout_ns;
}

void CameraBuffer::dropOlderThan(Nanos oldest_ns) {
  while (frames_.size() > 1 && frames_.front().capture_time_ns < oldest_ns) frames_.pop_front();
}

std::optional<Nanos> CameraBuffer::newestCapture() const {
  if (frames_.empty()) return std::nullopt;
  return frames_.back().capture_time_ns;
}

Track2D predictTrack(const Track2D& track, double dt_s) {
  Track2D out = track;
  const cv::Point2d shift = track.velocity * dt_s;
  out.foot += shift;
  out.box.x += shift.x;
  out.box.y += shift.y;
  return out;
}

}  // namespace panoptes::fusion
