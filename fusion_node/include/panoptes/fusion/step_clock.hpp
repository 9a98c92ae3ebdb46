#pragma once
// When fusion steps (the node's pacing, in the core so it is tested in
// memory): as soon as every live camera has reported up to the next step
// time, or when the slowest is later than the latency budget allows. No
// clock read: the node passes its wall clock.
//
// A capture time more than `max_clock_ahead_s` ahead of the receiving clock
// is refused (observe() says why) and moves nothing: taken, it would be its
// camera's newest capture, pull the step time into the future and every
// genuine, older Tracks2D after it would be late for the core (docs/security.md,
// "What the nodes refuse").
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "panoptes/common/time.hpp"

namespace panoptes::fusion {

class StepClock {
 public:
  StepClock(double rate_hz, double budget_s, double camera_timeout_s, double max_clock_ahead_s);
  // Notes that `camera` has reported up to `capture_ns`, received at
  // `wall_now`. Returns why it was refused ("" when taken).
  std::string observe(const std::string& camera, Nanos capture_ns, Nanos wall_now);
  // The step time due now, if any (capture-time clock).
  std::optional<Nanos> due(Nanos wall_now);
  std::uint64_t refusedAhead() const { return refused_ahead_; }

 private:
  Nanos period_ns_, budget_ns_, timeout_ns_;
  double max_ahead_s_;
  struct Seen {
    Nanos newest_capture = 0;
    Nanos wall = 0;
  };
  std::map<std::string, Seen> cameras_;
  Nanos last_step_ = 0;
  std::uint64_t refused_ahead_ = 0;
};

}  // namespace panoptes::fusion
