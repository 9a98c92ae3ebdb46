#include <algorithm>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include <set>

#include "panoptes/tracker/detection.hpp"
#include "panoptes/eval/mot.hpp"
#include "panoptes/tracker/template_match.hpp"
#include "panoptes/tracker/tracker.hpp"
#include "synthetic_scene.hpp"

namespace panoptes::tracker {
namespace {

using testing::SyntheticScene;
using testing::TruthBox;
using testing::Walker;

constexpr std::int64_t kFrameNs = 66'666'667;  // 15 frames/s, as the standard scenario
constexpr int kEnter = 15;                      // walkers appear after the 10 warm-up frames

// The tests check what they got with ASSERT_TRUE(tracker.ok()), so that
// refused settings fail the test with the error instead of crashing on an
// empty value.
Expected<Tracker> make(const config::TrackerConfig& c = {}, std::vector<cv::Mat> templates = {}) {
  return Tracker::create(c, std::move(templates));
}

// The live (not tentative, not deleted) track whose box overlaps `box` most.
const Track* bestTrack(const Tracks& tracks, const cv::Rect2d& box, double min_iou = 0.3) {
  const Track* best = nullptr;
  double best_iou = min_iou;
  for (const auto& t : tracks) {
    if (t.state == TrackState::kTentative || t.state == TrackState::kDeleted) continue;
    const double o = iou(t.box, box);
    if (o > best_iou) {
      best_iou = o;
      best = &t;
    }
  }
  return best;
}

struct Recording {
  std::vector<Tracks> frames;
  std::vector<std::vector<TruthBox>> truth;
};

Recording record(Tracker& tracker, const SyntheticScene& scene, int frames) {
  Recording r;
  cv::Mat image;
  for (int f = 0; f < frames; ++f) {
    std::vector<TruthBox> truth;
    scene.render(f, image, &truth);
    r.frames.push_back(tracker.update(image, f * kFrameNs));
    r.truth.push_back(truth);
  }
  return r;
}

TEST(TrackerLifecycle, SingleWalkerConfirmedAndFollowed) {
  SyntheticScene scene;
  scene.add({{20, 90}, {3, 0.5}, {24, 60}, {40, 60, 200}, 1.0, kEnter});
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, scene, 70);
  std::set<std::uint64_t> ids;
  for (int f = kEnter + 4; f < 70; ++f) {
    ASSERT_EQ(r.truth[f].size(), 1u);
    const Track* t = bestTrack(r.frames[f], r.truth[f][0].box, 0.5);
    ASSERT_NE(t, nullptr) << "frame " << f;
    ids.insert(t->id);
    EXPECT_NEAR(t->foot.y, r.truth[f][0].box.br().y, 4) << "frame " << f;
  }
  EXPECT_EQ(ids.size(), 1u);
  // 3 px/frame at 15 frames/s = 45 px/s; the filter within 10 px/s.
  const Track* last = bestTrack(r.frames[69], r.truth[69][0].box);
  ASSERT_NE(last, nullptr);
  EXPECT_NEAR(last->velocity.x, 45, 10);
  EXPECT_NEAR(last->velocity.y, 7.5, 10);
  EXPECT_GT(last->path.size(), 40u);
  EXPECT_TRUE(isTemplateMethod(last->method) || last->method == MatchMethod::kDetection) << name(last->method);
}

// 3 px/frame behind a 70 px wide occluder: fully hidden while its left
// edge goes from 140 to 186, i.e. about 15 frames = 1 s at 15 frames/s.
SyntheticScene hiddenForASecond() {
  SyntheticScene scene;
  scene.add({{20, 90}, {3, 0}, {24, 60}, {200, 80, 40}, 1.0, kEnter});
  scene.addOccluder(cv::Rect(140, 60, 70, 120));
  return scene;
}

TEST(TrackerLifecycle, HiddenForASecondPickedUpWithSameId) {
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, hiddenForASecond(), kEnter + 85);
  std::uint64_t before = 0, after = 0;
  int coasting_frames = 0;
  for (int f = kEnter; f < kEnter + 85; ++f) {
    for (const auto& t : r.frames[f])
      if (t.state == TrackState::kCoasting) ++coasting_frames;
    if (r.truth[f].empty() || r.truth[f][0].visibility < 0.99) continue;
    const Track* t = bestTrack(r.frames[f], r.truth[f][0].box, 0.5);
    if (!t) continue;
    if (r.truth[f][0].box.x < 140) before = t->id;
    if (r.truth[f][0].box.x > 215 && after == 0) after = t->id;
  }
  ASSERT_NE(before, 0u) << "never tracked before the occluder";
  ASSERT_NE(after, 0u) << "never tracked after the occluder";
  EXPECT_EQ(before, after);
  EXPECT_GE(coasting_frames, 8) << "it must have been hidden (coasting) for a while";
}

TEST(TrackerResults, CoastingBoxesAreInResultsOnlyWhenAsked) {
  // The same hidden walker: its coasting frames are predictions. A result
  // file holds them only with a coasting allowance, and only that long.
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, hiddenForASecond(), kEnter + 85);
  int coasting = 0, by_default = 0, within_half_s = 0, longer = 0;
  for (const auto& frame : r.frames)
    for (const auto& t : frame) {
      if (t.state != TrackState::kCoasting) continue;
      ++coasting;
      if (inResults(t)) ++by_default;
      if (inResults(t, 0.5)) ++within_half_s;
      if (t.coast_s > 0.5) ++longer;
    }
  ASSERT_GE(coasting, 8) << "it must have been hidden (coasting) for a while";
  EXPECT_EQ(by_default, 0);
  EXPECT_EQ(within_half_s, coasting - longer);
  EXPECT_GT(longer, 0);
  for (const auto& frame : r.frames)
    for (const auto& t : frame) {
      if (t.state == TrackState::kConfirmed) {
        EXPECT_TRUE(inResults(t));
      }
      if (t.state == TrackState::kTentative || t.state == TrackState::kDeleted) {
        EXPECT_FALSE(inResults(t, 10));
      }
    }
}

TEST(TrackerResults, EachTrackReportsItsOwnLook) {
  // Two walkers far apart in other colours: each confirmed track's look is
  // measured from its clean detections, and the two differ.
  SyntheticScene scene;
  scene.add({{20, 60}, {2, 0}, {24, 60}, {40, 40, 210}, 1.0, kEnter});
  scene.add({{280, 150}, {-2, 0}, {24, 60}, {200, 160, 30}, 1.0, kEnter});
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, scene, kEnter + 40);
  std::vector<const Track*> confirmed;
  for (const auto& t : r.frames.back())
    if (t.state == TrackState::kConfirmed) confirmed.push_back(&t);
  ASSERT_EQ(confirmed.size(), 2u);
  ASSERT_TRUE(appearance::usable(confirmed[0]->look));
  ASSERT_TRUE(appearance::usable(confirmed[1]->look));
  EXPECT_GT(*appearance::distance(confirmed[0]->look, confirmed[1]->look), 0.5);
  // The look of a track changes little while its walker looks the same.
  const Track* earlier = nullptr;
  for (const auto& t : r.frames[r.frames.size() - 15])
    if (t.id == confirmed[0]->id) earlier = &t;
  ASSERT_NE(earlier, nullptr);
  ASSERT_TRUE(appearance::usable(earlier->look));
  EXPECT_LT(*appearance::distance(earlier->look, confirmed[0]->look), 0.2);
}

TEST(TrackerLifecycle, TwoCrossingWalkersKeepTheirIds) {
  SyntheticScene scene;
  scene.add({{20, 80}, {4, 0.3}, {24, 60}, {40, 40, 210}, 1.0, kEnter});
  scene.add({{276, 95}, {-4, -0.3}, {24, 60}, {200, 160, 30}, 1.0, kEnter});
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const int frames = kEnter + 62;
  const Recording r = record(*tracker, scene, frames);
  std::map<int, std::uint64_t> early, late;
  for (int f = kEnter + 6; f < frames; ++f) {
    for (const auto& truth : r.truth[f]) {
      const Track* t = bestTrack(r.frames[f], truth.box, 0.5);
      if (!t) continue;
      const double x = truth.box.x;
      const bool before_crossing = truth.walker == 0 ? x < 90 : x > 160;
      const bool after_crossing = truth.walker == 0 ? x > 170 : x < 80;
      if (before_crossing) early[truth.walker] = t->id;
      if (after_crossing && !late.count(truth.walker)) late[truth.walker] = t->id;
    }
  }
  ASSERT_EQ(early.size(), 2u);
  ASSERT_EQ(late.size(), 2u);
  EXPECT_NE(early[0], early[1]);
  EXPECT_EQ(early[0], late[0]);
  EXPECT_EQ(early[1], late[1]);
}

// Two people who walk side by side, the one behind catching up and
// passing close in front of the camera's view of the other: their blobs
// merge. With the calibration's person size (constant here) the merged
// blob is fitted with a box per person, and each track keeps its own:
// both are reported at their boxes (IoU >= 0.5) with their own ids in
// most frames of the merge. Without the fit and the split by tracks, one
// of them is lost for most of it.
TEST(TrackerDetection, PeopleWalkingSideBySideKeepABoxEach) {
  auto run = [](bool fit) {
    SyntheticScene scene;
    scene.add({{20, 90}, {4, 0}, {24, 60}, {40, 40, 210}, 1.0, kEnter});
    scene.add({{70, 86}, {3, 0}, {24, 60}, {200, 160, 30}, 1.0, kEnter});
    config::TrackerConfig c;
    c.set_fit_persons(fit);
    c.set_track_split(fit);
    auto tracker = Tracker::create(c, {}, [](const cv::Point2d&) { return std::optional<cv::Size2d>(cv::Size2d(24, 60)); });
    EXPECT_TRUE(tracker.ok()) << tracker.error().str();
    const Recording r = record(*tracker, scene, kEnter + 48);
    int both = 0, merged = 0;
    for (int f = kEnter + 30; f < kEnter + 48; ++f) {  // boxes overlap from frame 26 on, 2-12 px apart
      ++merged;
      const Track* a = bestTrack(r.frames[f], r.truth[f][0].box, 0.5);
      const Track* b = bestTrack(r.frames[f], r.truth[f][1].box, 0.5);
      both += a && b && a->id != b->id;
    }
    return std::pair{both, merged};
  };
  const auto [with_fit, frames] = run(true);
  const auto [without, frames_too] = run(false);
  std::printf("side by side: %d of %d frames with the fit, %d without\n", with_fit, frames, without);
  EXPECT_GE(with_fit, frames * 8 / 10) << "with the fit: " << with_fit << " of " << frames << " frames";
  EXPECT_LT(without, with_fit) << "without: " << without << " of " << frames_too;
}

TEST(TrackerLifecycle, LeavingTargetIsDeletedOnce) {
  SyntheticScene scene;
  scene.add({{220, 90}, {5, 0}, {24, 60}, {40, 200, 40}, 1.0, kEnter});
  config::TrackerConfig c;
  c.set_max_coast_s(0.5);
  auto tracker = make(c);
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, scene, kEnter + 40);
  int deleted = 0;
  std::uint64_t deleted_id = 0;
  for (const auto& tracks : r.frames)
    for (const auto& t : tracks)
      if (t.state == TrackState::kDeleted && t.hits >= 3) {
        ++deleted;
        deleted_id = t.id;
      }
  EXPECT_EQ(deleted, 1);
  for (const auto& t : r.frames.back()) EXPECT_NE(t.id, deleted_id) << "a deleted track is reported once";
}

TEST(TrackerLifecycle, GrowingTargetBoxFollowsItsSize) {
  // Walking towards the camera: 1.5 % bigger per frame, 2.4x over 60 frames.
  SyntheticScene scene;
  scene.add({{100, 40}, {0.5, 0.2}, {20, 50}, {180, 60, 160}, 1.015, kEnter});
  config::TrackerConfig c;
  c.set_max_area(100000);
  auto tracker = make(c);
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, scene, kEnter + 60);
  const auto& truth = r.truth.back();
  ASSERT_EQ(truth.size(), 1u);
  const Track* t = bestTrack(r.frames.back(), truth[0].box, 0.5);
  ASSERT_NE(t, nullptr);
  // Height within 10 % of the truth (~120 px).
  EXPECT_NEAR(t->box.height, truth[0].box.height, 0.1 * truth[0].box.height);
}

TEST(TrackerLifecycle, LoneTargetIsReportedAtItsDetection) {
  // A target no other track touches, whose detection has about its size,
  // is reported where that detection is (it fits the target's pixels; the
  // filter's box lags behind by its noise model). The same detector beside
  // the tracker, on the same frames, gives the blob to compare with.
  SyntheticScene scene;
  scene.add({{120, 40}, {1.5, 0.5}, {16, 40}, {180, 60, 160}, 1.02, kEnter});
  config::TrackerConfig c;
  c.set_max_area(100000);
  // The detector beside the tracker learns everywhere: so must the tracker's
  // for the boxes to be the same (held regions are TrackerDetection's).
  c.set_hold_tracked(false);
  auto tracker = make(c);
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  ForegroundDetector detector(c);
  cv::Mat image;
  int compared = 0;
  for (int f = 0; f < kEnter + 30; ++f) {
    std::vector<TruthBox> truth;
    scene.render(f, image, &truth);
    const Tracks tracks = tracker->update(image, f * kFrameNs);
    const std::vector<Blob> blobs = detector.detect(image);
    if (f < kEnter + 6 || truth.empty()) continue;
    const Track* t = bestTrack(tracks, truth[0].box, 0.3);
    ASSERT_NE(t, nullptr) << "frame " << f;
    ASSERT_EQ(blobs.size(), 1u) << "frame " << f;
    EXPECT_NE(t->method, MatchMethod::kPrediction) << "frame " << f << ": measured";
    EXPECT_NEAR(t->box.x, blobs[0].box.x, 1e-6) << "frame " << f;
    EXPECT_NEAR(t->box.y, blobs[0].box.y, 1e-6) << "frame " << f;
    EXPECT_NEAR(t->box.width, blobs[0].box.width, 1e-6) << "frame " << f;
    EXPECT_NEAR(t->box.height, blobs[0].box.height, 1e-6) << "frame " << f;
    EXPECT_NEAR(t->foot.y, blobs[0].box.br().y, 1e-6) << "frame " << f;
    ++compared;
  }
  EXPECT_GE(compared, 20);
}

// A person who walks in and then stands still for 16 s: at the learning
// rate the background model absorbs a still person in about 4 s, unless it
// is kept from learning under the tracked target (hold_tracked).
bool stillTracked(bool hold) {
  SyntheticScene scene;
  scene.add({{150, 90}, {0, 0}, {24, 60}, {40, 120, 200}, 1.0, kEnter});
  config::TrackerConfig c;
  c.set_hold_tracked(hold);
  auto tracker = make(c);
  EXPECT_TRUE(tracker.ok()) << tracker.error().str();
  if (!tracker.ok()) return false;
  cv::Mat image;
  const int frames = kEnter + 16 * 15;
  Tracks tracks;
  std::vector<TruthBox> truth;
  for (int f = 0; f < frames; ++f) {
    scene.render(f, image, &truth);
    tracks = tracker->update(image, f * kFrameNs);
  }
  const Track* t = truth.empty() ? nullptr : bestTrack(tracks, truth[0].box, 0.5);
  return t != nullptr && t->state == TrackState::kConfirmed;
}

TEST(TrackerDetection, APersonStandingStillStaysTracked) {
  EXPECT_TRUE(stillTracked(true)) << "held: the person stays foreground and tracked";
  EXPECT_FALSE(stillTracked(false)) << "without holding, the model learns the person into the background";
}

// The whole scene darkens by a quarter over 3 s (a cloud, lights dimmed)
// while a person walks through: counts the frames from the start of the
// change in which a confirmed track covers nobody, and those in which the
// person is tracked.
struct DimmingRun {
  int false_frames = 0;
  int tracked_frames = 0;
  int frames = 0;
};
DimmingRun dimming(bool compensate) {
  SyntheticScene scene;
  scene.add({{10, 90}, {2, 0}, {24, 60}, {40, 120, 200}, 1.0, kEnter});
  config::TrackerConfig c;
  c.set_compensate_brightness(compensate);
  auto tracker = make(c);
  EXPECT_TRUE(tracker.ok()) << tracker.error().str();
  DimmingRun run;
  if (!tracker.ok()) return run;
  const int dim_start = kEnter + 30, dim_frames = 45, end = dim_start + 90;
  cv::Mat image;
  std::vector<TruthBox> truth;
  for (int f = 0; f < end; ++f) {
    scene.render(f, image, &truth);
    const double gain = 1.0 - 0.25 * std::clamp((f - dim_start) / static_cast<double>(dim_frames), 0.0, 1.0);
    image.convertTo(image, -1, gain, 0);
    const Tracks tracks = tracker->update(image, f * kFrameNs);
    if (f < dim_start) continue;
    ++run.frames;
    bool false_track = false;
    for (const auto& t : tracks) {
      if (t.state != TrackState::kConfirmed) continue;
      bool covers = false;
      for (const auto& b : truth) covers = covers || iou(t.box, b.box) > 0.3;
      false_track = false_track || !covers;
    }
    if (false_track) ++run.false_frames;
    if (!truth.empty() && bestTrack(tracks, truth[0].box, 0.5) != nullptr) ++run.tracked_frames;
  }
  return run;
}

TEST(TrackerDetection, ASceneThatDarkensAsAWholeIsNotForeground) {
  const DimmingRun on = dimming(true), off = dimming(false);
  EXPECT_LE(on.false_frames, on.frames / 20) << "compensated: " << on.false_frames << " of " << on.frames << " frames with a false track";
  EXPECT_GE(on.tracked_frames, on.frames * 9 / 10) << on.tracked_frames << " of " << on.frames;
  // Without the compensation the same change costs: the check that the
  // scene is hard enough for the test to mean something.
  EXPECT_GT(off.false_frames + (off.frames - off.tracked_frames), 3 * (on.false_frames + (on.frames - on.tracked_frames)) + 5)
      << "uncompensated: " << off.false_frames << " false, " << off.tracked_frames << " tracked of " << off.frames;
}

TEST(TrackerLifecycle, TargetPassingBehindAnotherCoastsAndKeepsItsId) {
  // Walker 1 (drawn last, in front) stands almost still; walker 0 passes
  // behind it. While hidden, walker 0's template finds walker 1: that is
  // not evidence, so its track coasts (not confirmed, no second box on
  // walker 1) and takes its target back with the same id.
  SyntheticScene scene;
  scene.add({{40, 90}, {3, 0}, {24, 60}, {40, 60, 200}, 1.0, kEnter});
  scene.add({{150, 92}, {0.2, 0}, {26, 62}, {200, 160, 30}, 1.0, kEnter});
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const int frames = kEnter + 80;
  const Recording r = record(*tracker, scene, frames);
  std::map<int, std::uint64_t> before, after;
  int overlapped = 0, doubled = 0;
  for (int f = kEnter + 8; f < frames; ++f) {
    ASSERT_EQ(r.truth[f].size(), 2u);
    const cv::Rect2d rear = r.truth[f][0].box, front = r.truth[f][1].box;
    const double overlap = (rear & front).area() / rear.area();
    if (overlap > 0.5) {
      ++overlapped;
      int on_front = 0;
      for (const auto& t : r.frames[f])
        if (t.state == TrackState::kConfirmed && iou(t.box, front) > 0.3) ++on_front;
      if (on_front > 1) ++doubled;
    }
    for (int w = 0; w < 2; ++w) {
      const Track* t = bestTrack(r.frames[f], r.truth[f][static_cast<std::size_t>(w)].box, 0.5);
      if (!t || t->state != TrackState::kConfirmed) continue;
      const double x = r.truth[f][0].box.x;
      if (x < 100) before[w] = t->id;
      if (x > 210 && !after.count(w)) after[w] = t->id;
    }
  }
  EXPECT_GE(overlapped, 8) << "walker 0 must have been behind walker 1 for a while";
  EXPECT_LE(doubled, 1) << "frames with two confirmed boxes on the front walker";
  ASSERT_EQ(before.size(), 2u);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(before[0], after[0]) << "the walker that passed behind";
  EXPECT_EQ(before[1], after[1]) << "the walker in front";
}

TEST(TrackerTemplate, TargetThatChangedItsLookGetsANewTemplate) {
  // The target turns: from frame `turn` on its pixels are inverted, which
  // no template of the old look matches and the drift guard refuses to
  // learn. Held by its clean detection, the track starts a new template
  // and anchor from it and is matched by template again, same id.
  SyntheticScene scene;
  scene.add({{40, 90}, {2, 0}, {24, 60}, {40, 60, 200}, 1.0, kEnter});
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const int turn = kEnter + 20, frames = kEnter + 45;
  cv::Mat image;
  std::uint64_t id_before = 0;
  std::vector<MatchMethod> after;
  std::set<std::uint64_t> ids_after;
  for (int f = 0; f < frames; ++f) {
    std::vector<TruthBox> truth;
    scene.render(f, image, &truth);
    if (f >= turn) {
      ASSERT_EQ(truth.size(), 1u);
      cv::Mat roi = image(cv::Rect(truth[0].box) & cv::Rect(0, 0, image.cols, image.rows));
      cv::bitwise_not(roi, roi);
    }
    const Tracks tracks = tracker->update(image, f * kFrameNs);
    if (truth.empty()) continue;
    const Track* t = bestTrack(tracks, truth[0].box, 0.5);
    if (f == turn - 1) {
      ASSERT_NE(t, nullptr);
      ASSERT_TRUE(isTemplateMethod(t->method)) << name(t->method);
      id_before = t->id;
    }
    if (f >= turn + 10) {
      ASSERT_NE(t, nullptr) << "frame " << f;
      after.push_back(t->method);
      ids_after.insert(t->id);
    }
  }
  EXPECT_EQ(ids_after, std::set<std::uint64_t>{id_before});
  const auto by_template = std::count_if(after.begin(), after.end(), isTemplateMethod);
  EXPECT_GE(by_template, static_cast<long>(after.size()) - 2) << "matched by template again after the turn";
}

TEST(TrackerColor, ColourModeFollowsColouredBlob) {
  SyntheticScene scene;
  scene.add({{20, 70}, {3, 1}, {24, 60}, {30, 30, 220}, 1.0, kEnter});
  config::TrackerConfig c;
  c.set_mode(config::MODE_COLOR);
  auto tracker = make(c);
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, scene, kEnter + 60);
  int followed = 0, by_colour = 0;
  for (int f = kEnter + 5; f < kEnter + 60; ++f) {
    ASSERT_EQ(r.truth[f].size(), 1u) << "frame " << f;
    const Track* t = bestTrack(r.frames[f], r.truth[f][0].box, 0.5);
    if (!t) continue;
    ++followed;
    if (t->method == MatchMethod::kColor) ++by_colour;
  }
  // 55 frames: followed in at least 50, by colour in most of them.
  EXPECT_GE(followed, 50);
  EXPECT_GE(by_colour, 40);
}

TEST(TrackerTemplateOnly, FindsGivenTemplateInFirstFrameAndFollowsIt) {
  SyntheticScene scene;
  scene.add({{60, 60}, {2.5, 1}, {26, 64}, {50, 170, 60}, 1.004, 0});
  scene.add({{250, 10}, {-1, 0}, {24, 60}, {160, 60, 60}, 1.0, 0});  // a distractor that never overlaps
  cv::Mat first;
  std::vector<TruthBox> truth;
  scene.render(0, first, &truth);
  ASSERT_EQ(truth.size(), 2u);
  const cv::Mat templ = first(cv::Rect(truth[0].box)).clone();  // the first walker, as a user would crop it
  config::TrackerConfig c;
  c.set_mode(config::MODE_TEMPLATE_ONLY);
  auto tracker = make(c, {templ});
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, scene, 60);
  ASSERT_FALSE(r.frames[0].empty()) << "not found in the first frame";
  ASSERT_FALSE(r.truth[0].empty());
  EXPECT_EQ(r.frames[0].size(), 1u) << "only the given template is tracked";
  EXPECT_GT(iou(r.frames[0][0].box, r.truth[0][0].box), 0.8);
  const std::uint64_t id = r.frames[0][0].id;
  for (int f = 1; f < 60; ++f) {
    ASSERT_FALSE(r.truth[f].empty()) << "frame " << f;
    ASSERT_EQ(r.frames[f].size(), 1u) << "frame " << f;
    EXPECT_EQ(r.frames[f][0].id, id);
    EXPECT_GT(iou(r.frames[f][0].box, r.truth[f][0].box), 0.6) << "frame " << f;
    EXPECT_TRUE(isTemplateMethod(r.frames[f][0].method)) << name(r.frames[f][0].method);
  }
  EXPECT_TRUE(tracker->foreground().empty()) << "no background model in this mode";
}

TEST(TrackerLifecycle, NoTracksOnStaticNoisyScene) {
  SyntheticScene scene;
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const Recording r = record(*tracker, scene, 60);
  for (int f = 0; f < 60; ++f)
    for (const auto& t : r.frames[f]) EXPECT_NE(t.state, TrackState::kConfirmed) << "frame " << f;
}

// A short generated sequence with crossings and an occluder, scored as
// MOTChallenge would. Measured on this sequence when the test was written:
// see the thresholds' comment.
TEST(TrackerRegression, SyntheticSequenceMotaAndIdf1) {
  SyntheticScene scene({480, 320}, 19);
  scene.add({{10, 60}, {3.2, 0.4}, {24, 62}, {40, 40, 210}, 1.0, kEnter});
  scene.add({{440, 80}, {-3.0, 0.2}, {26, 64}, {200, 160, 30}, 1.0, kEnter});
  scene.add({{200, 220}, {1.5, -1.0}, {22, 58}, {60, 190, 60}, 1.0, kEnter + 10});
  scene.add({{300, 20}, {-1.0, 1.2}, {20, 52}, {170, 60, 170}, 1.004, kEnter + 20});
  scene.addOccluder(cv::Rect(230, 40, 30, 130));
  auto tracker = make();
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  std::vector<eval::MotEntry> gt, results;
  cv::Mat image;
  for (int f = 0; f < kEnter + 110; ++f) {
    std::vector<TruthBox> truth;
    scene.render(f, image, &truth);
    for (const auto& t : truth) gt.push_back({f + 1, t.walker + 1, t.box, 1, 1, t.visibility});
    for (const auto& t : tracker->update(image, f * kFrameNs)) {
      if (t.state == TrackState::kConfirmed) {  // as bench_tracker_eval reports
        results.push_back({f + 1, static_cast<long>(t.id), t.box, t.score, 1, 1});
      }
    }
  }
  const eval::MotMetrics m = eval::evaluateMot(gt, results);
  RecordProperty("mota", std::to_string(m.mota));
  RecordProperty("idf1", std::to_string(m.idf1));
  std::printf("synthetic regression: %s\n", eval::summary(m).c_str());
  // Measured when written: MOTA 0.81, IDF1 0.79 (4 walkers, 2 crossings,
  // one pillar). The thresholds sit about 0.1 below, so that a change
  // that breaks occlusion handling or identity keeping fails here while
  // tuning noise does not.
  EXPECT_GE(m.mota, 0.70);
  EXPECT_GE(m.idf1, 0.68);
}

}  // namespace
}  // namespace panoptes::tracker
