// The alarm_node process over real DDS: Targets3D that put a target inside a
// zone raise an alarm; a reader matched from the start gets its RAISED with
// the snapshot cut from the camera's latest frame, and no snapshot again
// (UPDATED and CLEARED carry none: it travels once); a participant that
// joins later receives the active alarm (transient-local); clearing reaches
// both; a participant that joins after the clear receives nothing of it (the
// instance is disposed: the topic holds only active alarms). A camera whose frames stop while
// its status goes on raises camera health. The node runs on one vendor and
// everything else on the other.
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/geometry/camera_model.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "support/bus_fixture.hpp"
#include "support/process.hpp"
#include "support/site_text.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;


struct VendorCase {
  bus::Vendor node;
  bus::Vendor others;
};

std::string caseName(const ::testing::TestParamInfo<VendorCase>& i) {
  auto n = [](bus::Vendor v) { return v == bus::Vendor::FastDds ? std::string("Fast") : std::string("Cyclone"); };
  return "Node" + n(i.param.node) + "Others" + n(i.param.others);
}

class AlarmNodeProcess : public ::testing::TestWithParam<VendorCase> {};

TEST_P(AlarmNodeProcess, SnapshotOnceLateJoinerGetsTheActiveAlarmAndNothingOnceCleared) {
  const VendorCase& c = GetParam();
  const std::string partition = testing::uniquePartition();
  const std::string dir = ::testing::TempDir();

  // A 2 m square zone around the ground point under pixel (320, 360) of cam1.
  auto model = geometry::CameraModel::create(
      "cam1", cv::Matx33d(395.16709009121649, 0, 319.5, 0, 395.16709009121649, 239.5, 0, 0, 1),
      {-0.06, 0.012, 0, 0}, cv::Matx33d::eye(), {0, 0, 0}, {640, 480});
  ASSERT_TRUE(model);
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(1.9705208277526582, -0.993887807464237, 0.53295303048019549), R);
  model = geometry::CameraModel::create("cam1", model->K(), model->distortion(), R,
                                      {-0.16782806430601532, 2.5461028079068129, 3.0346654234693378}, {640, 480});
  ASSERT_TRUE(model);
  const auto hit = model->groundHit({320, 360});
  ASSERT_TRUE(hit);
  const double zx = hit->point.x, zy = hit->point.y;
  const std::string site_file = dir + "/alarm-node-site-" + partition + ".pbtxt";
  {
    std::ofstream f(site_file);
    f << testing::kStandardCam1;
    f << "zones { id: \"lobby\" points { x: " << zx - 1 << " y: " << zy - 1 << " } points { x: " << zx + 1
      << " y: " << zy - 1 << " } points { x: " << zx + 1 << " y: " << zy + 1 << " } points { x: " << zx - 1
      << " y: " << zy + 1 << " } }\n";
    f << "rules { id: \"r_lobby\" kind: RULE_ZONE_INTRUSION zone: \"lobby\" debounce_s: 0.2 cooldown_s: 1 "
         "snapshot: true }\n";
    f << "sinks { id: \"log\" log {} }\n";
  }

  auto others = testing::openParticipant(c.others, partition);
  bus::Publisher<msg::Targets3D> targets(*others, bus::Topic::Targets3D);
  bus::Publisher<msg::Frame> frames(*others, bus::Topic::Frames, "cam1");  // as cam1's camera node
  bus::Subscriber<msg::NodeStatus> status(*others, bus::Topic::Status);
  bus::Subscriber<msg::Alarm> live(*others, bus::Topic::Alarms, {}, 1024);

  testing::Process node({ALARM_NODE, "--config", site_file, "--dds", std::string(bus::vendorName(c.node)),
                         "--domain", std::to_string(testing::testDomain()), "--partition", partition,
                         "--node-id", "test-alarm", "--log-level", "warn"},
                        {}, dir + "/alarm-node-" + partition + ".log");

  // A grey gradient frame from cam1 and a target standing at (x, y).
  cv::Mat image(480, 640, CV_8UC3);
  for (int r = 0; r < image.rows; ++r) image.row(r).setTo(cv::Scalar(r / 2, 128, 255 - r / 2));
  std::uint64_t seq = 0;
  const std::int64_t born = wallNs() - 30 * kNsPerSecond;
  auto publishStep = [&](double x, double y) {
    const std::int64_t now = wallNs();
    msg::Frame f;
    f.set_camera_id("cam1");
    f.set_seq(++seq);
    f.set_capture_time_ns(now);
    f.set_width(640);
    f.set_height(480);
    f.set_encoding(msg::BGR8);
    f.set_step(640 * 3);
    f.set_data(image.data, image.total() * image.elemSize());
    frames.publish(f, "cam1", now);
    msg::Targets3D m;
    m.set_time_ns(now);
    m.set_step(seq);
    auto* t = m.add_targets();
    t->set_global_id(7);
    t->mutable_position()->set_x(x);
    t->mutable_position()->set_y(y);
    t->add_cameras("cam1");
    t->set_state(msg::TARGET_CONFIRMED);
    t->set_height_m(1.7);
    t->set_first_seen_ns(born);
    targets.publish(m, "", now);
  };

  // Every message of the live reader, in order.
  std::vector<msg::Alarm> heard;
  auto listen = [&] {
    while (auto s = live.take()) heard.push_back(std::move(s->msg));
  };

  // Until the live reader has the RAISED: the target in the zone.
  std::optional<msg::Alarm> raised;
  const auto raise_end = std::chrono::steady_clock::now() + 20s;
  while (!raised && std::chrono::steady_clock::now() < raise_end && node.running()) {
    publishStep(zx, zy);
    std::this_thread::sleep_for(100ms);
    listen();
    for (const auto& a : heard)
      if (a.rule_id() == "r_lobby" && a.state() == msg::RAISED) raised = a;
  }
  ASSERT_TRUE(raised) << "no RAISED of r_lobby within 20 s";
  ASSERT_EQ(raised->target_ids_size(), 1);
  EXPECT_EQ(raised->target_ids(0), 7u);
  EXPECT_EQ(raised->zone_id(), "lobby");
  EXPECT_EQ(raised->evidence().snapshot_camera(), "cam1");
  const std::string& jpeg = raised->evidence().snapshot_jpeg();
  const cv::Mat crop = cv::imdecode(std::vector<unsigned char>(jpeg.begin(), jpeg.end()), cv::IMREAD_COLOR);
  ASSERT_FALSE(crop.empty()) << "no JPEG snapshot in the RAISED's evidence";
  // A 1.7 m person about 3-4 m from the camera: taller than wide, tens of pixels at least.
  EXPECT_GT(crop.rows, crop.cols);
  EXPECT_GT(crop.rows, 40);
  const std::string alarm_id = raised->alarm_id();

  // A new participant joins now and gets the active alarm without asking.
  auto late = testing::openParticipant(c.others, partition);
  bus::Subscriber<msg::Alarm> alarms(*late, bus::Topic::Alarms);
  std::optional<msg::Alarm> got;
  const auto late_end = std::chrono::steady_clock::now() + 10s;
  while (!got && std::chrono::steady_clock::now() < late_end) {
    publishStep(zx, zy);
    while (auto s = alarms.wait(100ms))
      if (s->msg.rule_id() == "r_lobby") got = s->msg;
  }
  ASSERT_TRUE(got) << "the late joiner received no alarm within 10 s";
  EXPECT_NE(got->state(), msg::CLEARED);
  EXPECT_EQ(got->alarm_id(), alarm_id);
  // At least one UPDATED before the clear (the update period is 1 s).
  for (int i = 0; i < 15; ++i) {
    publishStep(zx, zy);
    std::this_thread::sleep_for(100ms);
  }

  // The target walks 5 m away: the same alarm is CLEARED, for both.
  bool cleared = false;
  const auto clear_end = std::chrono::steady_clock::now() + 10s;
  while (!cleared && std::chrono::steady_clock::now() < clear_end) {
    publishStep(zx + 5, zy);
    while (auto s = alarms.wait(100ms))
      if (s->msg.alarm_id() == alarm_id && s->msg.state() == msg::CLEARED) cleared = true;
  }
  EXPECT_TRUE(cleared) << "no CLEARED for " << alarm_id << " at the late joiner within 10 s";
  std::this_thread::sleep_for(200ms);
  listen();
  int updates = 0, clears = 0, raises = 0;
  for (const auto& a : heard) {
    if (a.alarm_id() != alarm_id) continue;
    raises += a.state() == msg::RAISED;
    updates += a.state() == msg::UPDATED;
    clears += a.state() == msg::CLEARED;
    if (a.state() != msg::RAISED) {
      EXPECT_TRUE(a.evidence().snapshot_jpeg().empty()) << "the snapshot travelled again";
    }
  }
  EXPECT_EQ(raises, 1);
  EXPECT_GE(updates, 1);
  EXPECT_EQ(clears, 1);

  // A participant that joins after the clear was disposed (the node's
  // status says so, 1 Hz) receives nothing of that alarm.
  bool disposed = false;
  const auto disposed_end = std::chrono::steady_clock::now() + 10s;
  while (!disposed && std::chrono::steady_clock::now() < disposed_end) {
    publishStep(zx + 5, zy);
    while (auto s = status.wait(100ms)) {
      const auto& m = s->msg.metrics();
      if (s->msg.node_id() == "test-alarm" && m.count("alarms_disposed") && m.at("alarms_disposed") >= 1)
        disposed = true;
    }
  }
  EXPECT_TRUE(disposed) << "the node reported no alarm disposed within 10 s of the clear";
  auto later = testing::openParticipant(c.others, partition);
  bus::Subscriber<msg::Alarm> after(*later, bus::Topic::Alarms);
  ASSERT_TRUE(testing::waitUntil([&] { return after.matchedWriters() > 0; })) << "the node's writer not matched";
  std::map<std::string, msg::AlarmState> seen;
  for (int i = 0; i < 20; ++i) {  // 2 s: transient-local history comes at once after matching
    publishStep(zx + 5, zy);
    while (auto s = after.wait(100ms)) seen[s->msg.alarm_id()] = s->msg.state();
  }
  EXPECT_TRUE(seen.empty()) << "the joiner after the clear got " << seen.size() << " alarm(s), first "
                            << (seen.empty() ? "" : seen.begin()->first);

  node.signal(SIGTERM);
  const auto code = node.wait(5s);
  ASSERT_TRUE(code.has_value()) << "alarm_node did not exit within 5 s of SIGTERM";
  EXPECT_EQ(*code, 0);
}

// Camera health through the status topic: a camera node that reports
// RUNNING with frames raises nothing; when its frame rate drops to 0 (frames
// stopped, status goes on) the alarm is raised; frames again clear it.
TEST_P(AlarmNodeProcess, ACameraWhoseFramesStopWhileItsStatusGoesOnRaisesCameraHealth) {
  const VendorCase& c = GetParam();
  const std::string partition = testing::uniquePartition();
  const std::string dir = ::testing::TempDir();
  const std::string site_file = dir + "/alarm-health-site-" + partition + ".pbtxt";
  {
    std::ofstream f(site_file);
    f << testing::kStandardCam1;
    f << "rules { id: \"r_health\" kind: RULE_CAMERA_HEALTH camera: \"cam1\" timeout_s: 1.5 debounce_s: 0 "
         "cooldown_s: 0 }\n";
  }
  auto others = testing::openParticipant(c.others, partition);
  bus::Publisher<msg::NodeStatus> camera_status(*others, bus::Topic::Status);
  bus::Subscriber<msg::Alarm> alarms(*others, bus::Topic::Alarms);
  testing::Process node({ALARM_NODE, "--config", site_file, "--dds", std::string(bus::vendorName(c.node)),
                         "--domain", std::to_string(testing::testDomain()), "--partition", partition,
                         "--node-id", "test-alarm-health", "--log-level", "warn"},
                        {}, dir + "/alarm-health-" + partition + ".log");
  auto report = [&](double fps) {
    msg::NodeStatus st;
    st.set_node_id("fake-cam1");
    st.set_role("camera");
    st.set_camera_id("cam1");
    st.set_state(msg::RUNNING);
    st.set_time_ns(wallNs());
    (*st.mutable_metrics())["fps"] = fps;
    camera_status.publish(st, st.node_id(), st.time_ns());
  };
  // Waits up to `timeout` for a r_health message in `state`, reporting `fps` every 200 ms.
  auto waitFor = [&](msg::AlarmState state, double fps, std::chrono::seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end && node.running()) {
      report(fps);
      while (auto s = alarms.wait(200ms))
        if (s->msg.rule_id() == "r_health" && s->msg.state() == state) return true;
    }
    return false;
  };
  // Frames flowing: no alarm for 3 s (twice the timeout) once the node runs.
  EXPECT_FALSE(waitFor(msg::RAISED, 15, 5s)) << "camera health raised while the camera delivered frames";
  // Frames stop, the status goes on: raised within the timeout plus the node's 1 s tick.
  EXPECT_TRUE(waitFor(msg::RAISED, 0, 10s)) << "no camera health alarm when the frames stopped";
  // Frames again: cleared.
  EXPECT_TRUE(waitFor(msg::CLEARED, 15, 10s)) << "the camera health alarm was not cleared";
  node.signal(SIGTERM);
  const auto code = node.wait(5s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
}

// A rogue participant publishes a Targets3D stamped 1.9 s ahead once a
// second, with nobody in it. Before, 1.9 s passed the node's 2 s bound and
// became its step clock: every genuine step after it was refused as older,
// and the intruder standing in the zone never raised. Now the rogue's steps
// are refused (counted in the node's status as refused.targets3d_ahead) and
// the genuine steps raise the alarm.
TEST_P(AlarmNodeProcess, ARogueStampingStepsAheadDoesNotSuppressAGenuineAlarm) {
  const VendorCase& c = GetParam();
  const std::string partition = testing::uniquePartition();
  const std::string dir = ::testing::TempDir();
  const std::string site_file = dir + "/alarm-rogue-site-" + partition + ".pbtxt";
  {
    std::ofstream f(site_file);
    f << testing::kStandardCam1;
    f << "zones { id: \"lobby\" points { x: 0 y: 0 } points { x: 10 y: 0 } points { x: 10 y: 10 } "
         "points { x: 0 y: 10 } }\n";
    f << "rules { id: \"r_lobby\" kind: RULE_ZONE_INTRUSION zone: \"lobby\" debounce_s: 0.2 }\n";
    f << "sinks { id: \"log\" log {} }\n";
  }
  auto fusion = testing::openParticipant(c.others, partition);
  auto rogue = testing::openParticipant(c.others, partition);
  bus::Publisher<msg::Targets3D> genuine(*fusion, bus::Topic::Targets3D);
  bus::Publisher<msg::Targets3D> forged(*rogue, bus::Topic::Targets3D);
  bus::Subscriber<msg::Alarm> alarms(*fusion, bus::Topic::Alarms, {}, 1024);
  bus::Subscriber<msg::NodeStatus> status(*fusion, bus::Topic::Status, {}, 1024);
  testing::Process node({ALARM_NODE, "--config", site_file, "--dds", std::string(bus::vendorName(c.node)),
                         "--domain", std::to_string(testing::testDomain()), "--partition", partition,
                         "--node-id", "test-alarm-rogue", "--log-level", "warn"},
                        {}, dir + "/alarm-rogue-" + partition + ".log");
  ASSERT_TRUE(testing::waitUntil([&] { return genuine.matchedReaders() > 0 && forged.matchedReaders() > 0; }))
      << "the node's Targets3D reader was not matched";
  const std::int64_t born = wallNs() - 30 * kNsPerSecond;
  std::uint64_t step = 0;
  auto publishStep = [&](bus::Publisher<msg::Targets3D>& pub, std::int64_t t, bool intruder) {
    msg::Targets3D m;
    m.set_time_ns(t);
    m.set_step(++step);
    if (intruder) {
      auto* x = m.add_targets();
      x->set_global_id(7);
      x->mutable_position()->set_x(5);
      x->mutable_position()->set_y(5);
      x->add_cameras("cam1");
      x->set_state(msg::TARGET_CONFIRMED);
      x->set_first_seen_ns(born);
    }
    pub.publish(m, "", t);
  };
  // Both writers matched on both sides before the first step, and the
  // rogue's steps first: the node's first step is a rogue one.
  std::this_thread::sleep_for(1s);
  for (int i = 0; i < 5; ++i) {
    publishStep(forged, wallNs() + 1'900'000'000, false);
    std::this_thread::sleep_for(100ms);
  }
  std::optional<msg::Alarm> raised;
  double refused_ahead = 0;
  const auto end = std::chrono::steady_clock::now() + 8s;
  for (int k = 0; std::chrono::steady_clock::now() < end && node.running() && !(raised && refused_ahead > 0); ++k) {
    const std::int64_t now = wallNs();
    if (k % 10 == 0) publishStep(forged, now + 1'900'000'000, false);  // once a second, first
    publishStep(genuine, now, true);                                  // 10 Hz, the intruder in the zone
    std::this_thread::sleep_for(100ms);
    while (auto a = alarms.take())
      if (a->msg.rule_id() == "r_lobby" && a->msg.state() == msg::RAISED) raised = a->msg;
    while (auto st = status.take()) {
      const auto& m = st->msg.metrics();
      if (st->msg.node_id() == "test-alarm-rogue" && m.count("refused.targets3d_ahead"))
        refused_ahead = m.at("refused.targets3d_ahead");
    }
  }
  EXPECT_TRUE(raised) << "the intruder raised no alarm within 8 s while the rogue stamped steps 1.9 s ahead";
  EXPECT_GE(refused_ahead, 1) << "the node's status counts no refused.targets3d_ahead";
  node.signal(SIGTERM);
  const auto code = node.wait(5s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
}

const VendorCase kCases[] = {
    {bus::Vendor::FastDds, bus::Vendor::CycloneDds},
    {bus::Vendor::CycloneDds, bus::Vendor::FastDds},
};
INSTANTIATE_TEST_SUITE_P(Vendors, AlarmNodeProcess, ::testing::ValuesIn(kCases), caseName);

}  // namespace
}  // namespace panoptes
