// The background's time constant in seconds at any frame rate
// (TrackerConfig.tuned_fps, learningRateFor in panoptes/tracker/detection.hpp).
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "panoptes/tracker/detection.hpp"

namespace panoptes::tracker {
namespace {

TEST(TrackerLearningRate, TheLearningRateForgetsAtTheSameSpeedInSeconds) {
  const double a = 0.002;
  EXPECT_NEAR(learningRateFor(a, 1.0 / 15, 15), a, 1e-15) << "at the tuned rate: as configured";
  // Two frames at 30 fps learn what one at 15 does.
  const double a30 = learningRateFor(a, 1.0 / 30, 15);
  EXPECT_NEAR(1 - (1 - a30) * (1 - a30), a, 1e-15);
  EXPECT_LT(a30, a);
  EXPECT_NEAR(learningRateFor(a, 2.0 / 15, 15), 1 - (1 - a) * (1 - a), 1e-15) << "a dropped frame's time is learnt";
  EXPECT_NEAR(learningRateFor(a, 60, 15), learningRateFor(a, 1, 15), 1e-15) << "an outage counts one second";
  EXPECT_EQ(learningRateFor(-1, 1.0 / 30, 15), -1) << "automatic stays automatic";
  EXPECT_EQ(learningRateFor(a, 1.0 / 30, 0), a) << "tuned_fps 0: no scaling";
  EXPECT_EQ(learningRateFor(a, 0, 15), a) << "no interval (first frame): one frame's";
}

// Seconds until a box that appears and stays is taken into the background
// (under half of it foreground), for a camera at `fps`.
double secondsToAbsorb(double fps, double tuned_fps) {
  config::TrackerConfig c;
  c.set_tuned_fps(tuned_fps);
  c.set_learning_rate(0.004);  // the default's 0.002 takes twice as long; the ratio is what is measured
  ForegroundDetector d(c);
  cv::RNG rng(7);
  const cv::Rect box(60, 40, 40, 40);
  const double appear_s = 2.0;
  bool seen = false;  // the box was foreground when it appeared
  for (int k = 0; k < static_cast<int>(60 * fps); ++k) {
    const double t = k / fps;
    cv::Mat frame(120, 160, CV_8UC3, cv::Scalar(90, 100, 110));
    cv::Mat noise(frame.size(), CV_8UC3);
    rng.fill(noise, cv::RNG::NORMAL, 0, 2);
    frame += noise;
    if (t >= appear_s) frame(box).setTo(cv::Scalar(200, 210, 220));
    d.detect(frame, {}, k == 0 ? 0.0 : 1.0 / fps);
    if (t < appear_s) continue;
    const double s = d.scale();
    const cv::Rect in_mask(static_cast<int>(box.x * s), static_cast<int>(box.y * s), static_cast<int>(box.width * s),
                           static_cast<int>(box.height * s));
    const bool foreground = cv::countNonZero(d.mask()(in_mask)) >= in_mask.area() / 2;
    if (!foreground) return seen ? t - appear_s : -2;
    seen = true;
  }
  return -1;
}

TEST(TrackerLearningRate, ABoxThatStaysJoinsTheBackgroundInTheSameSecondsAt15And30Fps) {
  const double at15 = secondsToAbsorb(15, 15), at30 = secondsToAbsorb(30, 15), unscaled30 = secondsToAbsorb(30, 0);
  std::printf("box taken into the background after: 15 fps %.2f s, 30 fps %.2f s (per frame as tuned: %.2f s)\n", at15,
              at30, unscaled30);
  ASSERT_GT(at15, 0);
  ASSERT_GT(at30, 0);
  EXPECT_NEAR(at30 / at15, 1.0, 0.15);
  EXPECT_LT(unscaled30 / at15, 0.7) << "per frame, a 30 fps camera would forget twice as fast";
}

}  // namespace
}  // namespace panoptes::tracker
