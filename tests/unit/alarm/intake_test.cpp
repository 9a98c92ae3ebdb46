// What the alarm node refuses before the engine sees it (intake.hpp), in
// memory: future-stamped steps and statuses, statuses that lie about their
// key or camera, a second writer speaking for a camera; and the engine on a
// site that names no camera.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include "panoptes/alarm/engine.hpp"
#include "panoptes/alarm/intake.hpp"

namespace panoptes::alarm {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;
constexpr std::int64_t kT0 = 1'765'000'000 * kSecond;

config::Site siteWith(const std::string& text) {
  config::Site s;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &s)) << text;
  return s;
}

// The attack: a rogue stamps a Targets3D 1.9 s ahead once a second, between
// genuine steps at 10 Hz stamped 50 ms in the past. Before, 1.9 s passed the
// 2 s bound, became the last step and shut out every genuine step for 1.9 s
// of each second. Now it is refused, counted, and every genuine step runs.
TEST(AlarmIntake, AFutureStampedStepIsRefusedAndDoesNotShutOutGenuineSteps) {
  StepGate gate(0.5);
  int genuine_taken = 0, rogue_taken = 0;
  for (int k = 0; k < 50; ++k) {  // 5 s
    const std::int64_t now = kT0 + k * kSecond / 10;
    if (k % 10 == 0 && gate.admit(now + 1'900'000'000, now).empty()) ++rogue_taken;
    if (gate.admit(now - 50'000'000, now).empty()) ++genuine_taken;
  }
  EXPECT_EQ(rogue_taken, 0);
  EXPECT_EQ(genuine_taken, 50);
  EXPECT_EQ(gate.refusals().at("targets3d_ahead"), 5u);
  EXPECT_EQ(gate.refusals().count("targets3d_behind"), 0u);
  EXPECT_EQ(gate.lastStep(), kT0 + 49 * kSecond / 10 - 50'000'000);
}

TEST(AlarmIntake, StepsWithinTheSkewAreTakenAndAStepBackIsRefused) {
  StepGate gate(0.5);
  EXPECT_EQ(gate.admit(kT0 + 400'000'000, kT0), "");  // a host 0.4 s ahead: within the bound
  const std::string why = gate.admit(kT0 + 600'000'000, kT0);
  EXPECT_NE(why.find("ahead of this host's clock"), std::string::npos) << why;
  EXPECT_NE(gate.admit(kT0, kT0), "");  // before the last step
  EXPECT_EQ(gate.refusals().at("targets3d_ahead"), 1u);
  EXPECT_EQ(gate.refusals().at("targets3d_behind"), 1u);
  EXPECT_EQ(gate.lastStep(), kT0 + 400'000'000);
}

CameraStatus cameraStatus(const std::string& cam, std::int64_t t, std::uint64_t writer = 1, double fps = 15) {
  CameraStatus s;
  s.key = s.node_id = "camera-" + cam;
  s.writer = writer;
  s.role = "camera";
  s.camera_id = cam;
  s.running = true;
  s.fps = fps;
  s.frames = 100;
  s.time_ns = t;
  return s;
}

std::optional<std::int64_t> seenAt(const CameraReports& r, const std::string& cam) {
  for (const auto& c : r.seen())
    if (c.camera_id == cam) return c.last_seen_ns;
  return std::nullopt;
}

const char* kTwoCameras = R"(cameras { id: "cam1" } cameras { id: "cam2" })";

TEST(AlarmIntake, AStatusStampedAheadIsRefusedAndDoesNotKeepItsCameraSeen) {
  CameraReports reports(siteWith(kTwoCameras), 0.5, 3);
  std::string why;
  EXPECT_TRUE(reports.take(cameraStatus("cam1", kT0), kT0, &why));
  // One status stamped an hour ahead would keep cam1 "seen" for an hour.
  EXPECT_FALSE(reports.take(cameraStatus("cam1", kT0 + 3600 * kSecond), kT0, &why));
  EXPECT_NE(why.find("ahead of this host's clock"), std::string::npos) << why;
  EXPECT_EQ(seenAt(reports, "cam1"), kT0);
  EXPECT_EQ(reports.refusals().at("status_ahead"), 1u);
}

TEST(AlarmIntake, AStatusWhoseKeyIsNotItsNodeIdOrWhoseCameraIsNotTheSitesIsRefused) {
  CameraReports reports(siteWith(kTwoCameras), 0.5, 3);
  std::string why;
  CameraStatus lying = cameraStatus("cam1", kT0);
  lying.key = "camera-cam2";
  EXPECT_FALSE(reports.take(lying, kT0, &why));
  EXPECT_FALSE(why.empty());
  // 500 invented cameras: none remembered.
  for (int i = 0; i < 500; ++i) EXPECT_FALSE(reports.take(cameraStatus("fake" + std::to_string(i), kT0), kT0, &why));
  EXPECT_TRUE(reports.seen().empty());
  EXPECT_EQ(reports.refusals().at("status_key"), 1u);
  EXPECT_EQ(reports.refusals().at("status_camera"), 500u);
  // Not refused, not seen: a tracker's status, a camera not running, one whose frames stopped.
  CameraStatus tracker = cameraStatus("cam1", kT0);
  tracker.role = "tracker";
  EXPECT_FALSE(reports.take(tracker, kT0, &why));
  EXPECT_EQ(why, "");
  EXPECT_FALSE(reports.take(cameraStatus("cam1", kT0, 1, 0), kT0, &why));
  EXPECT_EQ(why, "");
}

// Pinning: a second writer cannot speak for a camera whose node is alive;
// after a clean stop (STOPPING) a new writer (the restarted node) is taken
// at once, after a crash once the holder has been silent for hold_s.
TEST(AlarmIntake, ASecondWriterCannotSpeakForACameraWhileItsHolderIsAlive) {
  CameraReports reports(siteWith(kTwoCameras), 0.5, 3);
  std::string why;
  // cam1's own node: frames stopped (fps 0), its status goes on.
  EXPECT_FALSE(reports.take(cameraStatus("cam1", kT0, /*writer=*/11, /*fps=*/0), kT0, &why));
  // A rogue says RUNNING with frames for cam1: refused.
  EXPECT_FALSE(reports.take(cameraStatus("cam1", kT0 + kSecond, 99), kT0 + kSecond, &why));
  EXPECT_NE(why.find("another writer"), std::string::npos) << why;
  EXPECT_FALSE(seenAt(reports, "cam1"));
  EXPECT_EQ(reports.refusals().at("status_writer"), 1u);

  // A crash: the holder silent for 3 s; then a new writer takes cam1.
  EXPECT_FALSE(reports.take(cameraStatus("cam1", kT0 + 2 * kSecond, 12), kT0 + 2 * kSecond, &why));
  EXPECT_TRUE(reports.take(cameraStatus("cam1", kT0 + 4 * kSecond, 12), kT0 + 4 * kSecond, &why)) << why;
  EXPECT_EQ(seenAt(reports, "cam1"), kT0 + 4 * kSecond);

  // A clean stop: the holder's STOPPING frees cam1 at once.
  CameraStatus last = cameraStatus("cam1", kT0 + 5 * kSecond, 12);
  last.running = false;
  last.stopping = true;
  EXPECT_FALSE(reports.take(last, kT0 + 5 * kSecond, &why));
  EXPECT_TRUE(reports.take(cameraStatus("cam1", kT0 + 6 * kSecond, 13), kT0 + 6 * kSecond, &why)) << why;
}

// The engine: with a site that names no camera, an invented camera id
// raises nothing (before, any id was taken: N ids, N alarms to every sink).
TEST(AlarmIntake, ASiteThatNamesNoCameraWatchesNoInventedCamera) {
  auto e = Engine::create(siteWith(R"(rules { id: "health" kind: RULE_CAMERA_HEALTH timeout_s: 1 debounce_s: 0 })"));
  ASSERT_TRUE(e.ok()) << e.error().str();
  std::size_t raised = 0;
  for (int k = 0; k < 40; ++k) {
    const std::int64_t t = kT0 + k * kSecond / 10;
    StepContext ctx;
    if (k == 0)
      for (int i = 0; i < 100; ++i) ctx.cameras.push_back({"fake" + std::to_string(i), t});
    for (const auto& a : e->step({}, t, ctx)) raised += a.state == AlarmState::Raised;
  }
  EXPECT_EQ(raised, 0u);
  EXPECT_EQ(e->foreignCameras(), 100u);
}

}  // namespace
}  // namespace panoptes::alarm
