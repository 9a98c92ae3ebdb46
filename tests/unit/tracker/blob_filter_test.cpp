#include <algorithm>
#include <array>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "panoptes/tracker/detection.hpp"
#include "panoptes/tracker/geometry.hpp"
#include "panoptes/tracker/tracker.hpp"

namespace panoptes::tracker {
namespace {

// The schema's defaults: area 150..60000 px^2, h/w 0.8..6, fill >= 0.25.
BlobLimits defaults() { return BlobLimits::from(config::TrackerConfig()); }

cv::Mat sceneMask() {
  cv::Mat mask(400, 400, CV_8U, cv::Scalar(0));
  cv::rectangle(mask, cv::Rect(20, 20, 3, 3), 255, cv::FILLED);               // speck: 9 px^2
  cv::rectangle(mask, cv::Rect(100, 20, 120, 10), 255, cv::FILLED);           // too flat: h/w 0.08
  cv::line(mask, cv::Point(20, 300), cv::Point(90, 370), 255, 3);             // too sparse: fill ~0.09
  cv::rectangle(mask, cv::Rect(300, 20, 8, 80), 255, cv::FILLED);             // too thin: h/w 10
  // A person: head, body, legs; about 30 x 90 px.
  cv::circle(mask, cv::Point(215, 210), 8, 255, cv::FILLED);
  cv::ellipse(mask, cv::Point(215, 245), cv::Size(15, 28), 0, 0, 360, 255, cv::FILLED);
  cv::rectangle(mask, cv::Rect(204, 265, 8, 36), 255, cv::FILLED);
  cv::rectangle(mask, cv::Rect(219, 265, 8, 36), 255, cv::FILLED);
  return mask;
}

TEST(TrackerBlobs, DropsSpecksFlatThinAndSparseKeepsPerson) {
  cv::Mat labels, stats, centroids;
  const auto blobs = findBlobs(sceneMask(), defaults(), 1.0, labels, stats, centroids);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].box.x, 200, 1);
  EXPECT_NEAR(blobs[0].box.y, 202, 1);
  EXPECT_NEAR(blobs[0].box.width, 30, 2);
  EXPECT_NEAR(blobs[0].box.height, 100, 2);
}

TEST(TrackerBlobs, EachLimitDropsWhatItShould) {
  cv::Mat labels, stats, centroids;
  const cv::Mat mask = sceneMask();
  BlobLimits open{0, 1e9, 0, 1e9, 0, 0, {}};
  EXPECT_EQ(findBlobs(mask, open, 1.0, labels, stats, centroids).size(), 5u);  // nothing filtered
  BlobLimits area = open;
  area.min_area = 150;
  EXPECT_EQ(findBlobs(mask, area, 1.0, labels, stats, centroids).size(), 4u);  // speck gone
  BlobLimits aspect = open;
  aspect.min_aspect = 0.8;
  aspect.max_aspect = 6;
  EXPECT_EQ(findBlobs(mask, aspect, 1.0, labels, stats, centroids).size(), 3u);  // flat and thin gone
  BlobLimits fill = open;
  fill.min_fill = 0.25;
  EXPECT_EQ(findBlobs(mask, fill, 1.0, labels, stats, centroids).size(), 4u);  // the diagonal gone
  BlobLimits small = open;
  small.max_area = 1500;  // the person is ~2000 px^2, the flat bar 1200
  EXPECT_EQ(findBlobs(mask, small, 1.0, labels, stats, centroids).size(), 4u);
}

// Two people side by side at different heights (one nearer): with the
// expected width of a person (30 px here) the blob is cut at the thinnest
// column between them, and each part's box fits its own pixels.
TEST(TrackerBlobs, PersonSizeSplitsPeopleSideBySideAtTheValley) {
  cv::Mat mask(300, 300, CV_8U, cv::Scalar(0));
  cv::rectangle(mask, cv::Rect(100, 100, 30, 100), 255, cv::FILLED);  // x 100..129, y 100..199
  cv::rectangle(mask, cv::Rect(130, 120, 4, 20), 255, cv::FILLED);    // arms touching: a thin bridge
  cv::rectangle(mask, cv::Rect(134, 110, 28, 90), 255, cv::FILLED);   // x 134..161, y 110..199
  BlobLimits limits = defaults();
  limits.person_aspect = 0;
  limits.person_size = [&](const cv::Point2d&) { return std::optional<cv::Size2d>(cv::Size2d(30, 100)); };
  cv::Mat labels, stats, centroids;
  auto blobs = findBlobs(mask, limits, 1.0, labels, stats, centroids);
  ASSERT_EQ(blobs.size(), 2u);
  EXPECT_NEAR(blobs[0].box.x, 100, 1);
  EXPECT_NEAR(blobs[0].box.width, 30, 3);
  EXPECT_NEAR(blobs[0].box.y, 100, 1);
  EXPECT_NEAR(blobs[1].box.x + blobs[1].box.width, 162, 1);
  EXPECT_NEAR(blobs[1].box.y, 110, 1);
  EXPECT_NEAR(blobs[1].box.height, 90, 1);

  // One person a third wider than expected (arms out) is left whole; so
  // is a blob where the camera knows no size (above the horizon).
  cv::Mat one(300, 300, CV_8U, cv::Scalar(0));
  cv::circle(one, cv::Point(120, 110), 9, 255, cv::FILLED);                                  // head
  cv::ellipse(one, cv::Point(120, 145), cv::Size(14, 28), 0, 0, 360, 255, cv::FILLED);        // body
  cv::rectangle(one, cv::Rect(100, 130, 40, 6), 255, cv::FILLED);                            // arms: 40 px
  cv::rectangle(one, cv::Rect(110, 165, 8, 35), 255, cv::FILLED);                            // legs
  cv::rectangle(one, cv::Rect(122, 165, 8, 35), 255, cv::FILLED);
  EXPECT_EQ(findBlobs(one, limits, 1.0, labels, stats, centroids).size(), 1u);
  limits.person_size = [](const cv::Point2d&) { return std::optional<cv::Size2d>(); };
  EXPECT_EQ(findBlobs(mask, limits, 1.0, labels, stats, centroids).size(), 1u);
}

// A person-shaped silhouette (head, body, legs: about 0.6 of its box)
// standing with its feet at `foot`, `w` x `h` pixels.
void drawPerson(cv::Mat& mask, cv::Point foot, int w, int h) {
  const int x = foot.x - w / 2, top = foot.y - h;
  cv::circle(mask, cv::Point(foot.x, top + h / 10), h / 10, 255, cv::FILLED);
  cv::ellipse(mask, cv::Point(foot.x, top + h * 2 / 5), cv::Size(w / 2, h * 22 / 100), 0, 0, 360, 255, cv::FILLED);
  cv::rectangle(mask, cv::Rect(x + w / 8, top + h / 2, w / 3, h / 2), 255, cv::FILLED);
  cv::rectangle(mask, cv::Rect(x + w - w / 8 - w / 3, top + h / 2, w / 3, h / 2), 255, cv::FILLED);
}

// People one behind another and a group of three: the blob is explained
// by person boxes of the calibrated size (here half the foot's row high,
// a third as wide), each fitted to the pixels nearest it; the one behind
// keeps its whole box down to its hidden feet.
TEST(TrackerBlobs, PersonFitSeparatesPeopleBehindAndBesideEachOther) {
  BlobLimits limits = defaults();
  limits.person_size = [](const cv::Point2d& foot) {
    return std::optional<cv::Size2d>(cv::Size2d(foot.y / 6, foot.y / 2));
  };
  cv::Mat labels, stats, centroids;
  cv::Mat behind(320, 320, CV_8U, cv::Scalar(0));
  drawPerson(behind, {150, 200}, 33, 100);  // behind: x 134..166, y 100..200
  drawPerson(behind, {128, 260}, 43, 130);  // in front: x 107..149, y 130..260
  auto blobs = findBlobs(behind, limits, 1.0, labels, stats, centroids);
  ASSERT_EQ(blobs.size(), 2u);
  std::sort(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) { return a.box.y < b.box.y; });
  EXPECT_NEAR(blobs[0].box.y, 100, 4);
  EXPECT_NEAR(blobs[0].box.y + blobs[0].box.height, 200, 8);
  EXPECT_NEAR(blobs[0].box.x + blobs[0].box.width, 167, 4);
  EXPECT_NEAR(blobs[1].box.y + blobs[1].box.height, 260, 2);
  EXPECT_NEAR(blobs[1].box.x, 107, 4);
  EXPECT_GT(iou(blobs[1].box, cv::Rect2d(107, 130, 43, 130)), 0.6);

  cv::Mat group(320, 320, CV_8U, cv::Scalar(0));
  for (const int x : {100, 130, 162}) drawPerson(group, {x, 240}, 40, 120);
  blobs = findBlobs(group, limits, 1.0, labels, stats, centroids);
  ASSERT_EQ(blobs.size(), 3u);
  std::sort(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) { return a.box.x < b.box.x; });
  for (int i = 0; i < 3; ++i) {
    const double cx = blobs[static_cast<std::size_t>(i)].box.x + blobs[static_cast<std::size_t>(i)].box.width / 2;
    EXPECT_NEAR(cx, (std::array{100, 130, 162})[static_cast<std::size_t>(i)], 6) << "person " << i;
  }
  // The fit off: the pair behind each other stays one blob.
  limits.fit_persons = false;
  EXPECT_EQ(findBlobs(behind, limits, 1.0, labels, stats, centroids).size(), 1u);
}

// A person whose legs are hidden (behind a wall): the blob is the upper
// half; its box is grown down to where a person with that head stands.
// A person's height grows 0.2 px per pixel lower in the image here.
TEST(TrackerBlobs, HiddenFeetAreExtendedToThePersonsHeight) {
  cv::Mat mask(300, 300, CV_8U, cv::Scalar(0));
  cv::rectangle(mask, cv::Rect(100, 100, 30, 40), 255, cv::FILLED);  // top 100, bottom 140
  BlobLimits limits = defaults();
  limits.person_size = [](const cv::Point2d& foot) {
    return std::optional<cv::Size2d>(cv::Size2d(30, 70 + 0.2 * (foot.y - 150)));
  };
  cv::Mat labels, stats, centroids;
  auto blobs = findBlobs(mask, limits, 1.0, labels, stats, centroids);
  ASSERT_EQ(blobs.size(), 1u);
  // foot = 100 + 70 + 0.2 (foot - 150): foot = 175.
  EXPECT_NEAR(blobs[0].box.y, 100, 0.5);
  EXPECT_NEAR(blobs[0].box.y + blobs[0].box.height, 175, 1.0);
  // A whole person (70 px where 75 are expected) is left as it is.
  cv::Mat whole(300, 300, CV_8U, cv::Scalar(0));
  cv::rectangle(whole, cv::Rect(100, 100, 30, 70), 255, cv::FILLED);
  blobs = findBlobs(whole, limits, 1.0, labels, stats, centroids);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_NEAR(blobs[0].box.height, 70, 0.5);
}

// The expected box of a 1.8 m x 0.5 m person from a camera 4 m high
// looking down 30 degrees, compared with the box around the projection
// of the person at the same place.
TEST(TrackerGeometry, PersonSizeMatchesTheProjectedPerson) {
  const cv::Matx33d K(500, 0, 320, 0, 500, 240, 0, 0, 1);
  auto cam = geometry::cameraLookingAt("cam", K, {}, {0, -8, 4}, {0, 0, 0}, {640, 480});
  ASSERT_TRUE(cam);
  const PersonSize size = personSizeFrom(*cam, 1.8, 0.5);
  const auto foot = cam->project({1, 0, 0});
  ASSERT_TRUE(foot);
  const auto got = size(*foot);
  ASSERT_TRUE(got);
  const auto head = cam->project({1, 0, 1.8});
  const auto left = cam->project({0.75, 0, 0.9}), right = cam->project({1.25, 0, 0.9});
  ASSERT_TRUE(head && left && right);
  EXPECT_NEAR(got->height, foot->y - head->y, 0.1 * got->height);
  // The box spans the person at every height: at least the waist's width,
  // wider by the perspective of the nearer feet.
  EXPECT_GE(got->width, right->x - left->x);
  EXPECT_LE(got->width, 1.3 * (right->x - left->x));
  // Farther away, smaller; above the horizon, unknown.
  const auto far_foot = cam->project({1, 10, 0});
  ASSERT_TRUE(far_foot);
  const auto far = size(*far_foot);
  ASSERT_TRUE(far);
  EXPECT_LT(far->height, 0.7 * got->height);
  auto level = geometry::cameraLookingAt("level", K, {}, {0, -8, 4}, {0, 0, 3}, {640, 480});
  ASSERT_TRUE(level);
  EXPECT_FALSE(personSizeFrom(*level, 1.8, 0.5)({320, 10}));
}

TEST(TrackerBlobs, HalfResolutionMaskReportsImagePixels) {
  cv::Mat half, labels, stats, centroids;
  cv::resize(sceneMask(), half, cv::Size(), 0.5, 0.5, cv::INTER_NEAREST);
  const auto blobs = findBlobs(half, defaults(), 0.5, labels, stats, centroids);
  ASSERT_EQ(blobs.size(), 1u);
  // Rounding at half resolution: within 2 image pixels.
  EXPECT_NEAR(blobs[0].box.x, 200, 2);
  EXPECT_NEAR(blobs[0].box.height, 100, 3);
  EXPECT_GT(blobs[0].area, 1500);
}

TEST(TrackerBlobs, DetectorFindsMovingBlobAfterWarmup) {
  config::TrackerConfig c;
  c.set_warmup_frames(5);
  ForegroundDetector detector(c);
  cv::RNG rng(3);
  cv::Mat background(240, 320, CV_8U);
  rng.fill(background, cv::RNG::UNIFORM, 60, 140);
  cv::GaussianBlur(background, background, cv::Size(5, 5), 1.2);
  std::vector<Blob> blobs;
  // The blob moves 4 px/frame from frame 70, when the automatic learning
  // rate (1/frames) has fallen low enough not to learn its inside.
  for (int f = 0; f < 80; ++f) {
    cv::Mat frame = background.clone();
    if (f >= 70) cv::rectangle(frame, cv::Rect(4 * (f - 70) + 100, 80, 24, 60), 230, cv::FILLED);
    blobs = detector.detect(frame);
    if (f < 5) {
      EXPECT_TRUE(blobs.empty()) << "warm-up frame " << f;
    }
  }
  ASSERT_EQ(blobs.size(), 1u);
  // The model runs at half resolution (2 px), its blur spreads each edge
  // by a pixel there (2 px), and the trailing columns, covered for 6
  // frames, start to be learnt: within 5 px.
  EXPECT_NEAR(blobs[0].box.x, 100 + 4 * 9, 5);
  EXPECT_NEAR(blobs[0].box.width, 24, 5);
  EXPECT_NEAR(blobs[0].box.height, 60, 5);
}

TEST(TrackerBlobs, IgnoreRegionHidesDetections) {
  config::TrackerConfig c;
  c.set_warmup_frames(5);
  auto* r = c.add_ignore();
  r->set_x(150);
  r->set_y(0);
  r->set_w(170);
  r->set_h(240);
  ForegroundDetector detector(c);
  cv::Mat background(240, 320, CV_8U, cv::Scalar(90));
  std::vector<Blob> blobs;
  for (int f = 0; f < 25; ++f) {
    cv::Mat frame = background.clone();
    if (f >= 20) cv::rectangle(frame, cv::Rect(200, 80, 24, 60), 230, cv::FILLED);
    blobs = detector.detect(frame);
  }
  EXPECT_TRUE(blobs.empty());
}

}  // namespace
}  // namespace panoptes::tracker
