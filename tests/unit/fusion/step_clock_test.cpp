// fusion's step clock (when to step) in memory: future-stamped Tracks2D of a
// site camera must not pull the steps into the future.
#include <gtest/gtest.h>

#include "panoptes/fusion/step_clock.hpp"

namespace panoptes::fusion {
namespace {

constexpr Nanos kSecond = 1'000'000'000;
constexpr Nanos kT0 = 1'765'000'000 * kSecond;

// The attack: a rogue publishes cam1's Tracks2D stamped 1.9 s ahead once a
// second between the genuine ones (15 Hz, 30 ms old when they arrive).
// Before, 1.9 s passed the 2 s bound, became cam1's newest capture and
// pulled the step time 1.9 s less the latency budget ahead: no step was due
// again until the clock caught up, and every genuine Tracks2D of those
// seconds was late for the core. Now the rogue's are refused and counted,
// and the steps follow the genuine captures.
TEST(FusionStepClock, CaptureTimesAheadOfTheClockAreRefusedAndDoNotPullTheStepsAhead) {
  StepClock clock(15, 0.2, 2.0, 0.5);
  int steps = 0;
  Nanos latest_step = 0;
  for (int k = 0; k < 75; ++k) {  // 5 s at 15 Hz
    const Nanos capture = kT0 + k * kSecond / 15;
    const Nanos now = capture + 30'000'000;
    if (k % 15 == 0) {
      EXPECT_NE(clock.observe("cam1", now + 1'900'000'000, now), "");
    }
    EXPECT_EQ(clock.observe("cam1", capture, now), "");
    EXPECT_EQ(clock.observe("cam2", capture, now), "");
    if (const auto t = clock.due(now)) {
      ++steps;
      EXPECT_LE(*t, now) << "a step time ahead of the clock";
      latest_step = *t;
    }
  }
  EXPECT_GE(steps, 70);
  EXPECT_EQ(latest_step, kT0 + 74 * kSecond / 15);
  EXPECT_EQ(clock.refusedAhead(), 5u);
}

TEST(FusionStepClock, CaptureTimesWithinTheSkewAreTaken) {
  StepClock clock(15, 0.2, 2.0, 0.5);
  EXPECT_EQ(clock.observe("cam1", kT0 + 400'000'000, kT0), "");  // its host 0.4 s ahead of ours
  const std::string why = clock.observe("cam1", kT0 + 600'000'000, kT0);
  EXPECT_NE(why.find("ahead of this host's clock"), std::string::npos) << why;
  EXPECT_EQ(clock.due(kT0), kT0 + 400'000'000);
}

}  // namespace
}  // namespace panoptes::fusion
