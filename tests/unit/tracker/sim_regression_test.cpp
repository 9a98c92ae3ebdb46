// Regression on the simulator's standard scenario: the first 20 s of cam1,
// scored as bench_tracker_eval scores it.
#include <gtest/gtest.h>

#include "panoptes/sim/world.hpp"
#include "panoptes/tracker/geometry.hpp"
#include "panoptes/eval/mot.hpp"
#include "panoptes/tracker/tracker.hpp"

namespace panoptes::tracker {
namespace {

TEST(TrackerSimRegression, StandardScenarioCam1First20Seconds) {
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  ASSERT_TRUE(world.has_value()) << error;
  // As tracker_node runs it: with the camera's calibration for the size of
  // a person at each place.
  const config::TrackerConfig settings;
  ASSERT_GT(world->site().cameras_size(), 0);
  auto camera = geometry::CameraModel::fromCalibration("cam1", world->site().cameras(0).calibration());
  ASSERT_TRUE(camera) << camera.error().str();
  auto tracker = Tracker::create(settings, {}, personSizeFrom(*camera, settings.person_height_m(), settings.person_width_m()));
  ASSERT_TRUE(tracker.ok()) << tracker.error().str();
  const int frames = std::min(world->frameCount(), static_cast<int>(20 * world->fps()));
  std::vector<eval::MotEntry> gt, results;
  cv::Mat bgr;
  for (int f = 0; f < frames; ++f) {
    if (world->inOutage(0, f)) continue;
    std::vector<sim::GroundTruthBox> boxes;
    world->render(0, f, bgr, &boxes);
    for (const auto& b : boxes) gt.push_back({f + 1, static_cast<long>(b.walker_id), {b.x, b.y, b.w, b.h}, 1, 1, b.visibility});
    const auto t_ns = world->startTimeNs() + static_cast<std::int64_t>(f * 1e9 / world->fps());
    for (const auto& t : tracker->update(bgr, t_ns)) {
      if (t.state == TrackState::kConfirmed) results.push_back({f + 1, static_cast<long>(t.id), t.box, t.score, 1, 1});
    }
  }
  const eval::MotMetrics m = eval::evaluateMot(gt, results);
  std::printf("sim regression cam1 20 s: %s\n", eval::summary(m).c_str());
  // Measured: MOTA 0.875, IDF1 0.93, 1 ID switch (5 walkers, two of them
  // side by side; CCOEFF_NORMED, clean detection boxes reported,
  // re-anchoring, hidden targets coasting).
  // Thresholds about 0.08 below (IDF1 0.12: one swap of a long track
  // costs 0.1): they catch a broken stage (detection offset, lost
  // identities), not tuning noise. The targets (0.80 / 0.75 mean
  // over four cameras) are checked by bench_tracker_eval --only default
  // --check (TrackerBench.DefaultMeetsTargets).
  EXPECT_GE(m.mota, 0.77);
  EXPECT_GE(m.idf1, 0.80);
}

}  // namespace
}  // namespace panoptes::tracker
