// The console core: camera health (down, frozen, waiting), paths, alarms
// and their acknowledgements, readiness, the map's fields of view.
#include <gtest/gtest.h>

#include "panoptes/console/site_state.hpp"
#include "panoptes/sim/world.hpp"

namespace panoptes::console {
namespace {

constexpr Nanos kS = kNsPerSecond;
constexpr Nanos kT0 = 1'800'000'000 * kS;  // an arbitrary wall clock

config::Site twoCameras() {
  config::Site site;
  site.set_name("test");
  site.add_cameras()->set_id("cam1");
  site.add_cameras()->set_id("cam2");
  return site;
}

SiteState stateOf(const config::Site& site) { return SiteState(siteMap(site, {}), settingsFrom(site), kT0); }

const CameraView& camera(const Health& h, const std::string& id) {
  for (const auto& c : h.cameras())
    if (c.id() == id) return c;
  static const CameraView none;
  ADD_FAILURE() << "no camera " << id;
  return none;
}

msg::NodeStatus status(const std::string& node, msg::NodeState state, double frames = 10) {
  msg::NodeStatus s;
  s.set_node_id(node);
  s.set_role(node.substr(0, node.find('-')));
  s.set_state(state);
  (*s.mutable_metrics())["frames"] = frames;
  (*s.mutable_metrics())["fps"] = frames > 0 ? 15 : 0;
  return s;
}

TEST(ConsoleSettings, CameraTimeoutComesFromTheHealthRuleThenTheConsole) {
  config::Site site = twoCameras();
  EXPECT_EQ(settingsFrom(site).timeoutOf("cam1"), 3 * kS);  // the default
  auto* all = site.add_rules();
  all->set_kind(config::RULE_CAMERA_HEALTH);
  all->set_timeout_s(5);
  auto* one = site.add_rules();
  one->set_kind(config::RULE_CAMERA_HEALTH);
  one->set_camera("cam2");
  one->set_timeout_s(1.5);
  Settings s = settingsFrom(site);
  EXPECT_EQ(s.timeoutOf("cam1"), 5 * kS);
  EXPECT_EQ(s.timeoutOf("cam2"), fromSeconds(1.5));
  site.mutable_console()->set_camera_timeout_s(2);
  s = settingsFrom(site);
  EXPECT_EQ(s.timeoutOf("cam1"), 2 * kS);
  EXPECT_EQ(s.timeoutOf("cam2"), 2 * kS);
  EXPECT_EQ(s.expected_nodes,
            (std::vector<std::string>{"fusion", "alarm", "camera-cam1", "tracker-cam1", "camera-cam2", "tracker-cam2"}));
}

TEST(ConsoleCameras, DownAfterItsTimeoutWithoutFrames) {
  SiteState st = stateOf(twoCameras());
  // Nothing yet, within the timeout of the console's start: waiting.
  EXPECT_EQ(camera(st.health(kT0 + kS), "cam1").health(), CAMERA_WAITING);
  // Never a frame, past the timeout: down.
  EXPECT_EQ(camera(st.health(kT0 + 4 * kS), "cam1").health(), CAMERA_DOWN);
  Nanos t = kT0 + 5 * kS;
  for (int i = 1; i <= 30; ++i, t += kS / 15)
    st.onFrame("cam1", static_cast<std::uint64_t>(i), t, 640, 480, t);
  EXPECT_EQ(camera(st.health(t), "cam1").health(), CAMERA_UP);
  EXPECT_EQ(camera(st.health(t), "cam1").frame_seq(), 30u);
  // The frames stop: still up for its timeout (3 s), down after.
  EXPECT_EQ(camera(st.health(t + 2900 * kNsPerMs), "cam1").health(), CAMERA_UP);
  const CameraView down = camera(st.health(t + 3100 * kNsPerMs), "cam1");
  EXPECT_EQ(down.health(), CAMERA_DOWN);
  EXPECT_NE(down.reason().find("no frame for 3.2 s"), std::string::npos) << down.reason();
  // The other camera is not affected by cam1.
  EXPECT_EQ(camera(st.health(t), "cam2").health(), CAMERA_DOWN);
}

// A page shows the camera (the console gets its frames) while its tracker
// runs 2 s behind. The camera dies: its tracker goes on reporting the
// frames it had queued, none newer than the last the console got; the
// camera is down its timeout after its last frame, not after the tracker's.
TEST(ConsoleCameras, DownAfterItsLastFrameEvenWithItsTrackerBehind) {
  SiteState st = stateOf(twoCameras());
  constexpr Nanos kBehind = 2 * kS;
  const Nanos died = kT0 + 10 * kS;
  // cam1's tracker reports at `t` the frame captured kBehind before.
  const auto trackerBehind = [&](SiteState& state, Nanos t) {
    msg::Tracks2D tr;
    tr.set_camera_id("cam1");
    tr.set_capture_time_ns(t - kBehind);
    state.onTracks(tr, t);
  };
  std::uint64_t seq = 0;
  Nanos last = 0;
  for (Nanos t = kT0; t <= died + kBehind; t += kS / 15) {
    if (t <= died) st.onFrame("cam1", ++seq, last = t, 640, 480, t + 20 * kNsPerMs);
    trackerBehind(st, t);
  }
  EXPECT_EQ(camera(st.health(died + 2900 * kNsPerMs), "cam1").health(), CAMERA_UP);
  const CameraView down = camera(st.health(died + 3100 * kNsPerMs), "cam1");
  EXPECT_EQ(down.health(), CAMERA_DOWN) << down.reason();
  EXPECT_EQ(down.last_frame_ns(), last);
  // Without a page, the tracker behind is all the console hears: its
  // reports keep the camera up while they come.
  SiteState blind = stateOf(twoCameras());
  Nanos t = kT0;
  for (; t <= died; t += kS / 15) trackerBehind(blind, t);
  EXPECT_EQ(camera(blind.health(t), "cam1").health(), CAMERA_UP);
  // A camera restarted with its clock set back an hour is up at once.
  for (int i = 0; i < 3; ++i, t += kS / 15) st.onFrame("cam1", ++seq, t - 3600 * kS, 640, 480, t);
  EXPECT_EQ(camera(st.health(t), "cam1").health(), CAMERA_UP);
  EXPECT_EQ(camera(st.health(t + 3100 * kNsPerMs), "cam1").health(), CAMERA_DOWN);
}

// The tracker says how many frames in a row repeated the picture
// (Tracks2D.same_picture_frames); the console needs no frames of its own.
TEST(ConsoleCameras, FrozenWhenItsTrackerSaysTheSamePictureCameForItsTimeout) {
  SiteState st = stateOf(twoCameras());
  Nanos t = kT0;
  auto tracks = [&](std::uint32_t same) {
    msg::Tracks2D tr;
    tr.set_camera_id("cam1");
    tr.set_capture_time_ns(t);
    tr.set_same_picture_frames(same);
    st.onTracks(tr, t);
  };
  for (int i = 0; i < 15; ++i, t += kS / 15) tracks(0);
  EXPECT_EQ(camera(st.health(t), "cam1").health(), CAMERA_UP);
  // The same picture again and again (a stuck encoder, a frozen stream).
  const Nanos frozen_from = t;
  tracks(0);  // the picture that then repeats
  std::uint32_t same = 0;
  for (t += kS / 15; t < frozen_from + 4 * kS; t += kS / 15) {
    tracks(++same);
    const auto h = camera(st.health(t), "cam1").health();
    if (t - frozen_from <= 3 * kS) {
      EXPECT_EQ(h, CAMERA_UP) << toSeconds(t - frozen_from);
    }
  }
  const CameraView v = camera(st.health(t), "cam1");
  EXPECT_EQ(v.health(), CAMERA_FROZEN);
  EXPECT_NE(v.reason().find("the same picture"), std::string::npos) << v.reason();
  // Frames a viewer's page brings in change nothing of it.
  st.onFrame("cam1", 99, t, 640, 480, t);
  EXPECT_EQ(camera(st.health(t), "cam1").health(), CAMERA_FROZEN);
  // A new picture: up at once.
  tracks(0);
  EXPECT_EQ(camera(st.health(t), "cam1").health(), CAMERA_UP);
  // Without frozen_check, the same repeats are only a live camera.
  config::Site site = twoCameras();
  site.mutable_console()->set_frozen_check(false);
  SiteState off = stateOf(site);
  t = kT0;
  for (std::uint32_t k = 0; k < 90; ++k, t += kS / 15) {
    msg::Tracks2D tr;
    tr.set_camera_id("cam1");
    tr.set_same_picture_frames(k);
    off.onTracks(tr, t);
  }
  EXPECT_EQ(camera(off.health(t), "cam1").health(), CAMERA_UP);
}

// Silence names who is silent: the camera node, or its tracker (through
// which the console hears of the camera).
TEST(ConsoleCameras, DownNamesTheSilentNode) {
  SiteState st = stateOf(twoCameras());
  msg::Tracks2D tr;
  tr.set_camera_id("cam1");
  tr.set_capture_time_ns(kT0 + kS);
  st.onTracks(tr, kT0 + kS);
  for (int i = 1; i <= 6; ++i) st.onStatus(status("camera-cam1", msg::RUNNING), kT0 + i * kS);
  const CameraView v = camera(st.health(kT0 + 6 * kS), "cam1");
  EXPECT_EQ(v.health(), CAMERA_DOWN);
  EXPECT_NE(v.reason().find("tracker-cam1 is not reporting"), std::string::npos) << v.reason();
  const CameraView both = camera(st.health(kT0 + 30 * kS), "cam1");
  EXPECT_NE(both.reason().find("camera-cam1 is not reporting"), std::string::npos) << both.reason();
}

TEST(ConsoleCameras, WaitingWhileItsNodeRunsWithoutFramesAndTracksCountWithoutFrozenCheck) {
  config::Site site = twoCameras();
  SiteState st = stateOf(site);
  st.onStatus(status("camera-cam1", msg::RUNNING, 0), kT0 + 9 * kS);
  EXPECT_EQ(camera(st.health(kT0 + 10 * kS), "cam1").health(), CAMERA_WAITING);
  EXPECT_EQ(camera(st.health(kT0 + 10 * kS), "cam2").health(), CAMERA_DOWN);
  // Without frozen_check the console sees no frames: the tracker's output tells.
  site.mutable_console()->set_frozen_check(false);
  SiteState open = stateOf(site);
  msg::Tracks2D tr;
  tr.set_camera_id("cam2");
  tr.set_capture_time_ns(kT0 + 9 * kS);
  tr.set_processing_ns(4 * kNsPerMs);
  tr.add_tracks()->set_state(msg::CONFIRMED);
  open.onTracks(tr, kT0 + 10 * kS);
  const CameraView v = camera(open.health(kT0 + 11 * kS), "cam2");
  EXPECT_EQ(v.health(), CAMERA_UP);
  EXPECT_EQ(v.tracks(), 1u);
  EXPECT_EQ(open.cameraFigures("cam2").processing->count(), 1u);
}

TEST(ConsoleMap, TargetsCarryTheirPathsAndGoWhenDeleted) {
  config::Site site = twoCameras();
  site.mutable_console()->set_path_s(2);
  SiteState st = stateOf(site);
  for (int i = 0; i < 60; ++i) {  // 4 s at 15 Hz
    msg::Targets3D step;
    step.set_time_ns(kT0 + i * kS / 15);
    step.set_step(static_cast<std::uint64_t>(i + 1));
    auto* t = step.add_targets();
    t->set_global_id(7);
    t->set_state(i % 10 == 9 ? msg::TARGET_COASTING : msg::TARGET_CONFIRMED);
    t->mutable_position()->set_x(0.1 * i);
    st.onTargets(step, kT0 + i * kS / 15);
  }
  MapTargets m = st.targets();
  ASSERT_EQ(m.targets_size(), 1);
  EXPECT_EQ(m.step(), 60u);
  // 2 s of path at 15 Hz, oldest first, ending where the target is.
  EXPECT_GE(m.targets(0).path_size(), 30);
  EXPECT_LE(m.targets(0).path_size(), 31);
  EXPECT_LT(m.targets(0).path(0).x(), m.targets(0).path(m.targets(0).path_size() - 1).x());
  EXPECT_DOUBLE_EQ(m.targets(0).path(m.targets(0).path_size() - 1).x(), 5.9);
  EXPECT_EQ(st.lastStepTargets(), 1u);
  msg::Targets3D gone;
  gone.set_time_ns(kT0 + 5 * kS);
  auto* t = gone.add_targets();
  t->set_global_id(7);
  t->set_state(msg::TARGET_DELETED);
  st.onTargets(gone, kT0 + 5 * kS);
  EXPECT_EQ(st.targets().targets_size(), 0);
  EXPECT_EQ(st.lastStepTargets(), 0u);
}

msg::Alarm alarm(const std::string& id, msg::AlarmState state, Nanos t, const std::string& jpeg = "") {
  msg::Alarm a;
  a.set_alarm_id(id);
  a.set_rule_id("r_zone");
  a.set_rule_kind("zone_intrusion");
  a.set_severity(msg::CRITICAL);
  a.set_state(state);
  a.set_raised_time_ns(kT0);
  a.set_time_ns(t);
  a.add_target_ids(3);
  if (!jpeg.empty()) a.mutable_evidence()->set_snapshot_jpeg(jpeg);
  return a;
}

msg::AlarmAck ack(const std::string& ack_id, const std::string& alarm_id, msg::AlarmAckKind kind, Nanos t,
                  const std::string& user = "ann", const std::string& comment = "") {
  msg::AlarmAck a;
  a.set_ack_id(ack_id);
  a.set_alarm_id(alarm_id);
  a.set_kind(kind);
  a.set_user(user);
  a.set_comment(comment);
  a.set_time_ns(t);
  a.set_console_id("console");
  return a;
}

TEST(ConsoleAlarms, LifecycleKeepsTheSnapshotAndCountsEachAlarmOnce) {
  SiteState st = stateOf(twoCameras());
  const auto v0 = st.alarmsVersion();
  st.onAlarm(alarm("a1", msg::RAISED, kT0, "\xff\xd8jpeg"), kT0);
  st.onAlarm(alarm("a1", msg::UPDATED, kT0 + kS), kT0 + kS);  // without the snapshot
  EXPECT_GT(st.alarmsVersion(), v0);
  AlarmList l = st.alarms();
  ASSERT_EQ(l.alarms_size(), 1);
  EXPECT_TRUE(l.alarms(0).active());
  EXPECT_TRUE(l.alarms(0).has_snapshot());
  EXPECT_TRUE(l.alarms(0).alarm().evidence().snapshot_jpeg().empty());  // the JSON carries no picture
  EXPECT_EQ(st.snapshot("a1"), "\xff\xd8jpeg");
  EXPECT_EQ(l.active(), 1u);
  auto counts = st.alarmCounts();
  EXPECT_EQ((counts[{"r_zone", "critical"}].raised), 1u);
  EXPECT_EQ((counts[{"r_zone", "critical"}].active), 1u);
  st.onAlarm(alarm("a1", msg::CLEARED, kT0 + 2 * kS), kT0 + 2 * kS);
  l = st.alarms();
  EXPECT_FALSE(l.alarms(0).active());
  EXPECT_EQ(l.alarms(0).cleared_ns(), kT0 + 2 * kS);
  counts = st.alarmCounts();
  EXPECT_EQ((counts[{"r_zone", "critical"}].raised), 1u);
  EXPECT_EQ((counts[{"r_zone", "critical"}].active), 0u);
  // A second alarm comes first in the list while active.
  st.onAlarm(alarm("a2", msg::RAISED, kT0 + 3 * kS), kT0 + 3 * kS);
  l = st.alarms();
  EXPECT_EQ(l.alarms(0).alarm().alarm_id(), "a2");
  EXPECT_EQ(l.alarms(1).alarm().alarm_id(), "a1");
}

TEST(ConsoleAlarms, OnlyTheMostRecentClearedAlarmsAreKept) {
  config::Site site = twoCameras();
  site.mutable_console()->set_recent_alarms(3);
  SiteState st = stateOf(site);
  for (int i = 0; i < 10; ++i) {
    const std::string id = "a" + std::to_string(i);
    st.onAlarm(alarm(id, msg::RAISED, kT0 + i * kS), kT0 + i * kS);
    if (i != 4) st.onAlarm(alarm(id, msg::CLEARED, kT0 + i * kS + 1), kT0 + i * kS + 1);
  }
  const AlarmList l = st.alarms();
  ASSERT_EQ(l.alarms_size(), 4);  // the active one and three cleared
  EXPECT_EQ(l.alarms(0).alarm().alarm_id(), "a4");
  EXPECT_EQ(l.alarms(1).alarm().alarm_id(), "a9");
  EXPECT_EQ(l.alarms(3).alarm().alarm_id(), "a7");
}

TEST(ConsoleAlarms, AcknowledgementsAttachOnceEvenBeforeTheirAlarm) {
  SiteState st = stateOf(twoCameras());
  // An ack of an alarm this console has not seen yet (a late joiner gets both).
  EXPECT_TRUE(st.onAck(ack("k1", "a1", msg::COMMENT, kT0 + 2 * kS, "bob", "on my way")));
  st.onAlarm(alarm("a1", msg::RAISED, kT0), kT0);
  EXPECT_TRUE(st.onAck(ack("k2", "a1", msg::ACKNOWLEDGE, kT0 + 3 * kS, "ann")));
  EXPECT_FALSE(st.onAck(ack("k2", "a1", msg::ACKNOWLEDGE, kT0 + 3 * kS, "ann")));  // the same note again
  EXPECT_TRUE(st.onAck(ack("k3", "a1", msg::ACKNOWLEDGE, kT0 + 4 * kS, "bob")));
  const AlarmView v = *st.alarm("a1");
  ASSERT_EQ(v.acks_size(), 3);
  EXPECT_EQ(v.acks(0).ack_id(), "k1");
  EXPECT_EQ(v.acks(0).comment(), "on my way");
  EXPECT_TRUE(v.acknowledged());
  EXPECT_EQ(v.acknowledged_by(), "ann");  // the first acknowledgement counts
  EXPECT_EQ(v.acknowledged_ns(), kT0 + 3 * kS);
  EXPECT_EQ(st.alarms().unacknowledged(), 0u);
  EXPECT_EQ(st.ackCounts().at("acknowledge"), 2u);
  EXPECT_EQ(st.ackCounts().at("comment"), 1u);
}

TEST(ConsoleAlarms, BadAcksAreRefusedWithAReason) {
  SiteState st = stateOf(twoCameras());
  st.onAlarm(alarm("a1", msg::RAISED, kT0), kT0);
  auto bad = ack("", "a1", msg::ACKNOWLEDGE, kT0);
  EXPECT_EQ(SiteState::checkAck(bad), "ack has no ack_id");
  EXPECT_FALSE(st.onAck(bad));
  bad = ack("k", "a1", msg::ALARM_ACK_KIND_UNSPECIFIED, kT0);
  EXPECT_NE(SiteState::checkAck(bad), "");
  bad = ack("k", "a1", msg::COMMENT, kT0);  // a comment needs words
  EXPECT_EQ(SiteState::checkAck(bad), "comment is empty");
  bad = ack("k", "a1", msg::COMMENT, kT0, "ann", std::string(SiteState::kMaxCommentBytes + 1, 'x'));
  EXPECT_NE(SiteState::checkAck(bad).find("at most 1000"), std::string::npos);
  bad = ack("k", "a1", msg::ACKNOWLEDGE, kT0, "");
  EXPECT_EQ(SiteState::checkAck(bad), "ack has no user");
  EXPECT_FALSE(st.alarm("a1")->acknowledged());
}

// A rogue's statuses: under another node's key, for cameras the site does
// not name, or for thousands of invented nodes. Refused and counted, or
// bounded: none shows as a camera's node, memory stays bounded.
TEST(ConsoleNodes, StatusesUnderAnotherKeyOrForForeignCamerasAreRefused) {
  SiteState st = stateOf(twoCameras());
  msg::NodeStatus lying = status("camera-cam1", msg::RUNNING);
  lying.set_camera_id("cam1");
  EXPECT_NE(st.onStatus(lying, "camera-cam2", kT0), "");
  msg::NodeStatus foreign = status("camera-cam9", msg::RUNNING);
  foreign.set_camera_id("cam9");
  EXPECT_NE(st.onStatus(foreign, "camera-cam9", kT0), "");
  EXPECT_TRUE(st.statuses().empty());
  EXPECT_EQ(st.refusals().at("status_key"), 1u);
  EXPECT_EQ(st.refusals().at("status_camera"), 1u);
  for (int i = 0; i < 5000; ++i) {
    const std::string id = "tool-" + std::to_string(i);
    EXPECT_EQ(st.onStatus(status(id, msg::RUNNING), id, kT0 + i), "");
  }
  EXPECT_EQ(st.statuses().size(), SiteState::kMaxNodes);
  EXPECT_EQ(st.statuses().count("tool-4999"), 1u);  // the newest kept, the oldest forgotten
  EXPECT_EQ(st.statuses().count("tool-0"), 0u);
  msg::NodeStatus genuine = status("camera-cam1", msg::RUNNING);
  genuine.set_camera_id("cam1");
  EXPECT_EQ(st.onStatus(genuine, "camera-cam1", kT0 + kS), "");
  EXPECT_TRUE(st.nodeUp("camera-cam1", kT0 + kS));
}

TEST(ConsoleNodes, ReadyWhenEveryExpectedNodeReports) {
  config::Site site = twoCameras();
  site.mutable_console()->add_expected_nodes("fusion");
  site.mutable_console()->add_expected_nodes("camera-cam1");
  SiteState st = stateOf(site);
  std::vector<std::string> missing;
  EXPECT_FALSE(st.ready(kT0, &missing));
  EXPECT_EQ(missing, (std::vector<std::string>{"fusion", "camera-cam1"}));
  st.onStatus(status("fusion", msg::RUNNING), kT0);
  st.onStatus(status("camera-cam1", msg::DEGRADED), kT0);
  EXPECT_TRUE(st.ready(kT0 + kS));
  // A status older than 3 periods is a node gone; STOPPING is one leaving.
  EXPECT_FALSE(st.ready(kT0 + 4 * kS));
  st.onStatus(status("fusion", msg::STOPPING), kT0 + 4 * kS);
  st.onStatus(status("camera-cam1", msg::RUNNING), kT0 + 4 * kS);
  missing.clear();
  EXPECT_FALSE(st.ready(kT0 + 4 * kS, &missing));
  EXPECT_EQ(missing, std::vector<std::string>{"fusion"});
  const Health h = st.health(kT0 + 4 * kS);
  EXPECT_EQ(h.nodes_size(), 2);
  EXPECT_FALSE(h.ready());
}

bool inside(const google::protobuf::RepeatedPtrField<msg::Point3>& poly, double x, double y) {
  bool in = false;
  for (int i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto &a = poly[i], &b = poly[j];
    if ((a.y() > y) != (b.y() > y) && x < (b.x() - a.x()) * (y - a.y()) / (b.y() - a.y()) + a.x()) in = !in;
  }
  return in;
}

TEST(ConsoleMap, FieldsOfViewOfTheStandardCamerasCoverWhatTheyLookAt) {
  const config::Scenario sc = sim::standardScenario();
  const SiteMap m = siteMap(sc.site(), {});
  EXPECT_EQ(m.name(), "standard");
  EXPECT_EQ(m.max_x(), 12);
  ASSERT_EQ(m.cameras_size(), 4);
  ASSERT_EQ(m.zones_size(), 2);
  ASSERT_EQ(m.tripwires_size(), 1);
  for (const auto& pose : sc.camera_poses()) {
    const MapCamera* cam = nullptr;
    for (const auto& c : m.cameras())
      if (c.id() == pose.camera()) cam = &c;
    ASSERT_NE(cam, nullptr) << pose.camera();
    EXPECT_NEAR(cam->position().x(), pose.position().x(), 1e-6) << pose.camera();
    EXPECT_NEAR(cam->position().y(), pose.position().y(), 1e-6) << pose.camera();
    EXPECT_GE(cam->fov_size(), 24) << pose.camera();
    EXPECT_TRUE(inside(cam->fov(), pose.look_at().x(), pose.look_at().y())) << pose.camera();
    // Behind the camera is outside its view.
    const double bx = 2 * pose.position().x() - pose.look_at().x(), by = 2 * pose.position().y() - pose.look_at().y();
    EXPECT_FALSE(inside(cam->fov(), bx, by)) << pose.camera();
  }
}

}  // namespace
}  // namespace panoptes::console
