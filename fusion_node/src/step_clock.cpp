#include "panoptes/fusion/step_clock.hpp"

#include <algorithm>

#include "panoptes/common/clock_ahead.hpp"

namespace panoptes::fusion {

StepClock::StepClock(double rate_hz, double budget_s, double camera_timeout_s, double max_clock_ahead_s)
    : period_ns_(fromSeconds(1.0 / rate_hz)),
      budget_ns_(fromSeconds(budget_s)),
      timeout_ns_(fromSeconds(camera_timeout_s)),
      max_ahead_s_(max_clock_ahead_s) {}

std::string StepClock::observe(const std::string& camera, Nanos capture_ns, Nanos wall_now) {
  std::string why = aheadOf(capture_ns, wall_now, max_ahead_s_, "capture time");
  if (!why.empty()) {
    ++refused_ahead_;
    return why;
  }
  auto& s = cameras_[camera];
  s.newest_capture = std::max(s.newest_capture, capture_ns);
  s.wall = wall_now;
  return {};
}

std::optional<Nanos> StepClock::due(Nanos wall_now) {
  Nanos ready = 0, newest = 0;
  bool any = false;
  for (const auto& [id, s] : cameras_) {
    if (wall_now - s.wall > timeout_ns_) continue;  // a silent camera does not hold steps back
    ready = any ? std::min(ready, s.newest_capture) : s.newest_capture;
    newest = std::max(newest, s.newest_capture);
    any = true;
  }
  if (!any) return std::nullopt;
  // Every live camera has reported up to `ready`; a late one may hold the
  // step back by the latency budget at most.
  const Nanos t = std::max(ready, newest - budget_ns_);
  if (last_step_ != 0 && t < last_step_ + period_ns_ - period_ns_ / 4) return std::nullopt;
  last_step_ = t;
  return t;
}

}  // namespace panoptes::fusion
