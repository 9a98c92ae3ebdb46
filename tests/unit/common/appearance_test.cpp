// The look of a person: measured from an image, compared, blended.
#include "panoptes/appearance/appearance.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "support/looks.hpp"

namespace panoptes::appearance {
namespace {

using panoptes::testing::look;

// A person 30 x 80 px at (x, 20) on a grey image: `shirt` above the
// middle, `trousers` below (BGR), plus sensor noise.
cv::Mat person(const cv::Scalar& shirt, const cv::Scalar& trousers, int x = 40, std::uint64_t seed = 1) {
  cv::Mat image(140, 160, CV_8UC3, cv::Scalar(120, 120, 120));
  cv::rectangle(image, cv::Rect(x, 20, 30, 40), shirt, cv::FILLED);
  cv::rectangle(image, cv::Rect(x, 60, 30, 40), trousers, cv::FILLED);
  cv::Mat noise(image.size(), CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(4));
  cv::Mat out;
  image.convertTo(out, CV_16SC3);
  out += noise;
  out.convertTo(image, CV_8UC3);
  return image;
}

const cv::Rect2d kBox(40, 20, 30, 80);

TEST(Appearance, DistanceFollowsTheBinLayout) {
  EXPECT_NEAR(*distance(look(2, 5), look(2, 5)), 0, 1e-6);
  // Hue is circular: bins 0 and 7 are neighbours, 0 and 4 opposite.
  const double next = *distance(look(0, 5), look(7, 5));
  const double far = *distance(look(0, 5), look(4, 5));
  EXPECT_GT(next, 0.1);
  EXPECT_LT(next, far);
  EXPECT_NEAR(far, 0.5, 1e-6);  // the upper body has nothing in common, the lower is the same
  EXPECT_NEAR(*distance(look(0, 0), look(4, 4)), 1, 1e-6);
  // Unknown (no weight, empty, another layout, not a number): no distance.
  EXPECT_FALSE(distance(look(1, 1, 0), look(1, 1)));
  EXPECT_FALSE(distance(Appearance{}, look(1, 1)));
  Appearance other = look(1, 1);
  other.upper.resize(16);
  other.lower.resize(16);
  EXPECT_FALSE(distance(other, look(1, 1)));
  EXPECT_FALSE(distance(look(1, 1, std::nanf("")), look(1, 1)));
}

TEST(Appearance, BlendFollowsTheViews) {
  Appearance model;
  float w = 0;
  blend(&model, &w, look(1, 1), 4);
  EXPECT_NEAR(*distance(model, look(1, 1)), 0, 1e-6);
  for (int k = 0; k < 20; ++k) blend(&model, &w, look(5, 5), 4);
  EXPECT_LT(*distance(model, look(5, 5)), 0.05);
  blend(&model, &w, Appearance{}, 4);  // an unknown look changes nothing
  EXPECT_LT(*distance(model, look(5, 5)), 0.05);
}

TEST(Appearance, MeasuredLooksTellPeopleApart) {
  const cv::Scalar red(30, 30, 200), blue(200, 60, 30), green(40, 180, 40), yellow(30, 200, 220);
  const Appearance a1 = measure(person(red, blue, 40, 1), kBox);
  const Appearance a2 = measure(person(red, blue, 40, 2), kBox);  // the same person, other noise
  const Appearance b = measure(person(green, yellow, 40, 3), kBox);
  const Appearance swapped = measure(person(blue, red, 40, 4), kBox);  // the same colours, other way up
  ASSERT_TRUE(usable(a1) && usable(a2) && usable(b) && usable(swapped));
  EXPECT_GT(a1.weight, 0.9f);
  EXPECT_LT(*distance(a1, a2), 0.1);
  EXPECT_GT(*distance(a1, b), 0.8);
  EXPECT_GT(*distance(a1, swapped), 0.8) << "upper and lower body are compared apart";
}

TEST(Appearance, OnlyTheForegroundAndAWholeBoxCount) {
  const cv::Scalar red(30, 30, 200), blue(200, 60, 30);
  const cv::Mat image = person(red, blue);
  // A mask at half size that covers only the left half of the person.
  cv::Mat mask(70, 80, CV_8U, cv::Scalar(0));
  cv::rectangle(mask, cv::Rect(20, 10, 8, 40), cv::Scalar(255), cv::FILLED);
  const Appearance half = measure(image, kBox, mask);
  ASSERT_TRUE(usable(half));
  EXPECT_LT(half.weight, 0.75f);
  EXPECT_GT(half.weight, 0.25f);
  EXPECT_LT(*distance(half, measure(image, kBox)), 0.1) << "the same colours";
  EXPECT_FALSE(usable(measure(image, kBox, cv::Mat(70, 80, CV_8U, cv::Scalar(0))))) << "no foreground, no look";
  // Cut by the image's edge, grey, or not a colour image: no look.
  EXPECT_FALSE(usable(measure(image, cv::Rect2d(140, 20, 30, 80))));
  EXPECT_FALSE(usable(measure(cv::Mat(140, 160, CV_8UC3, cv::Scalar(90, 90, 90)), kBox)));
  EXPECT_FALSE(usable(measure(cv::Mat(140, 160, CV_8U, cv::Scalar(90)), kBox)));
  EXPECT_FALSE(usable(measure(cv::Mat(), kBox)));
}

}  // namespace
}  // namespace panoptes::appearance
