// Alarm snapshots on rendered frames of the standard scenario: the crop cut
// around a walker's 3-D position holds the walker's ground-truth box, and the
// frame store keeps one recent frame per wanted camera.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "panoptes/alarm/snapshot.hpp"
#include "panoptes/common/frame_codec.hpp"
#include "panoptes/sim/world.hpp"

namespace panoptes::alarm {
namespace {

struct Scene {
  sim::World world;
  SnapshotCutter cutter;
};

Scene scene() {
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  EXPECT_TRUE(world) << error;
  std::vector<std::string> problems;
  auto cutter = SnapshotCutter::create(world->site(), {}, &problems);
  EXPECT_TRUE(problems.empty()) << problems.front();
  return {std::move(*world), std::move(cutter)};
}

std::shared_ptr<const msg::Frame> frameOf(const sim::World& world, std::size_t camera, int f, msg::Encoding enc) {
  cv::Mat bgr;
  world.render(camera, f, bgr);
  auto out = std::make_shared<msg::Frame>();
  std::string error;
  EXPECT_TRUE(encodeFrame(bgr, enc, 90, out.get(), &error)) << error;
  out->set_camera_id(world.cameras()[camera].id());
  out->set_capture_time_ns(world.groundTruth(f).time_ns);
  return out;
}

// A frame, camera and walker with the walker fully visible and away from the border.
struct Sight {
  int frame = -1;
  std::size_t camera = 0;
  sim::WalkerState walker;
  sim::GroundTruthBox box;
};

// The capture time of the sight's frame: the tests' "now" at the store.
std::int64_t t0(const sim::World& world, const Sight& sight) { return world.groundTruth(sight.frame).time_ns; }

Sight findSight(const sim::World& world) {
  for (int f = 30; f < world.frameCount(); f += 15) {
    const auto gt = world.groundTruth(f);
    for (std::size_t c = 0; c < gt.boxes.size(); ++c)
      for (const auto& b : gt.boxes[c]) {
        if (b.visibility < 0.99 || b.h < 60 || b.x < 20 || b.y < 20 || b.x + b.w > 620 || b.y + b.h > 460) continue;
        for (const auto& w : gt.walkers)
          if (w.id == b.walker_id) return {f, c, w, b};
      }
  }
  return {};
}

double coveredFraction(const cv::Rect& crop, const sim::GroundTruthBox& b) {
  const cv::Rect2d inter = cv::Rect2d(crop) & cv::Rect2d(b.x, b.y, b.w, b.h);
  return inter.area() / (b.w * b.h);
}

TEST(AlarmSnapshot, TheCropOfARenderedFrameHoldsTheWalker) {
  Scene s = scene();
  const Sight sight = findSight(s.world);
  ASSERT_GE(sight.frame, 0) << "no fully visible walker in the standard scenario";
  const std::string cam = s.world.cameras()[sight.camera].id();
  for (const msg::Encoding enc : {msg::BGR8, msg::JPEG}) {
    FrameStore frames(s.cutter.cameras());
    frames.put(frameOf(s.world, sight.camera, sight.frame, enc), s.world.groundTruth(sight.frame).time_ns);
    SnapshotTarget t;
    t.position = sight.walker.position;
    t.height_m = sight.walker.height_m;
    t.cameras = {"nowhere", cam};  // an unknown camera is skipped
    t.time_ns = s.world.groundTruth(sight.frame).time_ns;
    const auto cut = s.cutter.cut(t, frames);
    ASSERT_TRUE(cut) << "encoding " << enc;
    EXPECT_EQ(cut->camera_id, cam);
    // The crop covers the walker's ground-truth box (the projection of the
    // same body the renderer drew; 0.97: rounding at the crop's edges) and
    // is not much larger than it (margin and the box's corners: < 4x area).
    EXPECT_GE(coveredFraction(cut->box, sight.box), 0.97);
    EXPECT_LT(cut->box.area(), 4 * sight.box.w * sight.box.h);
    const cv::Mat jpeg = cv::imdecode(std::vector<unsigned char>(cut->jpeg.begin(), cut->jpeg.end()),
                                      cv::IMREAD_COLOR);
    ASSERT_FALSE(jpeg.empty()) << "the snapshot is not a JPEG";
    EXPECT_EQ(jpeg.cols, cut->box.width);
    EXPECT_EQ(jpeg.rows, cut->box.height);
  }
}

TEST(AlarmSnapshot, AResizedFrameIsCutAtItsOwnScale) {
  Scene s = scene();
  const Sight sight = findSight(s.world);
  ASSERT_GE(sight.frame, 0);
  cv::Mat bgr, half;
  s.world.render(sight.camera, sight.frame, bgr);
  cv::resize(bgr, half, {bgr.cols / 2, bgr.rows / 2});
  auto f = std::make_shared<msg::Frame>();
  ASSERT_TRUE(encodeFrame(half, msg::BGR8, 90, f.get()));
  f->set_camera_id(s.world.cameras()[sight.camera].id());
  f->set_capture_time_ns(s.world.groundTruth(sight.frame).time_ns);
  FrameStore frames(s.cutter.cameras());
  frames.put(f, f->capture_time_ns());
  SnapshotTarget t{sight.walker.position, sight.walker.height_m, {f->camera_id()}, f->capture_time_ns()};
  const auto cut = s.cutter.cut(t, frames);
  ASSERT_TRUE(cut);
  sim::GroundTruthBox b = sight.box;
  b.x /= 2, b.y /= 2, b.w /= 2, b.h /= 2;
  EXPECT_GE(coveredFraction(cut->box, b), 0.95);
}

TEST(AlarmSnapshot, NoSnapshotFromAnOldFrameAnUnwantedCameraOrBehindTheCamera) {
  Scene s = scene();
  const Sight sight = findSight(s.world);
  ASSERT_GE(sight.frame, 0);
  const std::string cam = s.world.cameras()[sight.camera].id();
  FrameStore frames(s.cutter.cameras());
  frames.put(frameOf(s.world, sight.camera, sight.frame, msg::JPEG), t0(s.world, sight));
  SnapshotTarget t{sight.walker.position, sight.walker.height_m, {cam}, s.world.groundTruth(sight.frame).time_ns};
  ASSERT_TRUE(s.cutter.cut(t, frames));
  SnapshotTarget late = t;
  late.time_ns += 2'000'000'000;  // the frame is 2 s older than the alarm (max_age_s 1)
  EXPECT_FALSE(s.cutter.cut(late, frames));
  // 2 m behind the camera: no box.
  const auto& model = s.world.cameras()[sight.camera];
  const cv::Vec3d axis = model.R().t() * cv::Vec3d(0, 0, 1);
  const cv::Vec3d behind_v = model.center() - 2.0 * axis;
  const cv::Point3d behind(behind_v[0], behind_v[1], behind_v[2]);
  EXPECT_FALSE(s.cutter.boxIn(cam, {behind, 0.1, {cam}, t.time_ns}, 640, 480));
  // A store only keeps the cameras it wants, and the newest frame of each.
  FrameStore only(std::set<std::string>{"camX"});
  only.put(frameOf(s.world, sight.camera, sight.frame, msg::JPEG), t0(s.world, sight));
  EXPECT_EQ(only.latest(cam), nullptr);
  FrameStore newest(s.cutter.cameras());
  auto f1 = frameOf(s.world, sight.camera, sight.frame + 1, msg::JPEG);
  auto f0 = frameOf(s.world, sight.camera, sight.frame, msg::JPEG);
  newest.put(f1, f1->capture_time_ns());
  newest.put(f0, f1->capture_time_ns());  // older: ignored
  EXPECT_EQ(newest.latest(cam), f1);
}

// One frame stamped far ahead would be "the latest" until its time came:
// every genuine frame ignored as older, no snapshot from that camera. It is
// refused and counted; genuine frames go on being kept.
TEST(AlarmSnapshot, AFrameStampedAheadOfTheClockIsRefusedAndPinsNothing) {
  Scene s = scene();
  const Sight sight = findSight(s.world);
  ASSERT_GE(sight.frame, 0);
  const std::string cam = s.world.cameras()[sight.camera].id();
  FrameStore frames(s.cutter.cameras(), 0.5);
  const std::int64_t now = t0(s.world, sight);
  auto genuine = frameOf(s.world, sight.camera, sight.frame, msg::JPEG);
  auto rogue = std::make_shared<msg::Frame>(*genuine);
  rogue->set_capture_time_ns(now + 3600'000'000'000);
  const std::string why = frames.put(rogue, now);
  EXPECT_NE(why.find("ahead of this host's clock"), std::string::npos) << why;
  EXPECT_EQ(frames.refusedAhead(), 1u);
  EXPECT_EQ(frames.put(genuine, now), "");
  EXPECT_EQ(frames.latest(cam), genuine);
  SnapshotTarget t{sight.walker.position, sight.walker.height_m, {cam}, now};
  EXPECT_TRUE(s.cutter.cut(t, frames));
}

}  // namespace
}  // namespace panoptes::alarm
