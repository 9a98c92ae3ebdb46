// camera_node against a real RTSP server (panoptes_test_rtsp on
// gst-rtsp-server, H.264, 127.0.0.1 only): the node's capture source reads
// the stream through its own code path (OpenCV, FFmpeg backend), and its
// status tells what happens when the server goes away and comes back, the
// picture freezes, the server never answers, or the path or credentials
// are wrong. The camera node runs on Cyclone DDS, the test's participant on
// Fast DDS, both on the loopback profiles in a partition of their own.
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/alarm.pb.h"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "support/bus_fixture.hpp"
#include "support/process.hpp"
#include "support/rtsp_fixture.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::string bin(const std::string& name) { return std::string(BIN_DIR) + "/" + name; }

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The backoffs a camera node logged ("reconnecting in 0.50 s"), in order.
std::vector<double> backoffsIn(const std::string& log) {
  std::vector<double> out;
  static const std::regex re("reconnecting in ([0-9.]+) s");
  for (auto it = std::sregex_iterator(log.begin(), log.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back(std::stod((*it)[1]));
  return out;
}

std::string joined(const std::vector<double>& v) {
  std::ostringstream s;
  for (double x : v) s << x << ' ';
  return s.str();
}

// The fixture server of tests/support/rtsp_fixture.hpp, from the build's bin.
struct RtspServer : testing::RtspServer {
  RtspServer(const std::string& log, std::vector<std::string> args)
      : testing::RtspServer(bin("panoptes_test_rtsp"), log, std::move(args)) {}
};
using testing::slurp;

class CameraRtsp : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/camera-rtsp-" + std::to_string(getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::create_directories(dir_);
    partition_ = testing::uniquePartition();
    sub_ = testing::openParticipant(bus::Vendor::FastDds, partition_);
    status_ = std::make_unique<bus::Subscriber<msg::NodeStatus>>(*sub_, bus::Topic::Status);
    clip_ = dir_ + "/clip.avi";
    // 4 s at 15 fps of a moving ball over noise: every frame differs.
    cv::VideoWriter w(clip_, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 15.0, cv::Size(320, 240));
    ASSERT_TRUE(w.isOpened());
    cv::RNG rng(7);
    for (int i = 0; i < 60; ++i) {
      cv::Mat f(240, 320, CV_8UC3, cv::Scalar(40, 80, 120));
      cv::Mat noise(240, 320, CV_8UC3);
      rng.fill(noise, cv::RNG::UNIFORM, 0, 24);
      f += noise;
      cv::circle(f, cv::Point(20 + 4 * i, 120), 20, cv::Scalar(255, 255, 255), -1);
      w.write(f);
    }
  }

  void TearDown() override {
    if (!HasFailure()) std::filesystem::remove_all(dir_);  // kept with the logs when a test fails
  }

  std::string server(const std::string& name) const { return dir_ + "/" + name + ".log"; }

  // A site of capture cameras: {id, url}; the timings short for a test.
  std::unique_ptr<testing::Process> camera(const std::string& id, const std::vector<std::pair<std::string, std::string>>& cams,
                                           const std::string& capture_extra = "") {
    const std::string site = dir_ + "/site-" + id + ".pbtxt";
    std::ofstream out(site);
    out << "require_calibration: false\n" << site_extra_;
    for (const auto& [cid, url] : cams)
      out << "cameras { id: \"" << cid << "\" capture { url: \"" << url
          << "\" read_timeout_s: 2 reconnect_initial_s: 0.5 reconnect_max_s: 2 " << capture_extra << " } }\n";
    out.close();
    return std::make_unique<testing::Process>(
        std::vector<std::string>{bin("camera_node"), "--config", site, "--camera", id, "--dds", "cyclonedds", "--domain",
                                 std::to_string(testing::testDomain()), "--partition", partition_, "--status-period",
                                 "0.2"},
        std::vector<std::string>{}, log(id));
  }
  std::string log(const std::string& id) const { return dir_ + "/camera-" + id + ".log"; }
  // After a failed open: about 11 s of retries logged at 0.5, 1 and 2 s
  // (reconnect_max_s), the node still running, and a SIGTERM that stops it
  // within 3 s.
  void expectBackoffThenCleanStop(testing::Process& cam, const std::string& against) {
    std::this_thread::sleep_for(9s);
    const std::string camera_log = slurp(log("cam1"));
    const auto backoffs = backoffsIn(camera_log);
    std::cout << "[ measured ] backoffs logged against " << against << " in ~11 s: " << joined(backoffs) << "\n";
    ASSERT_GE(backoffs.size(), 3u) << camera_log;
    EXPECT_DOUBLE_EQ(backoffs[0], 0.5);
    EXPECT_DOUBLE_EQ(backoffs[1], 1.0);
    EXPECT_DOUBLE_EQ(backoffs[2], 2.0);
    EXPECT_TRUE(cam.running());
    const auto t = Clock::now();
    cam.signal(SIGTERM);
    EXPECT_EQ(cam.wait(5s), 0) << "camera_node hung on " << against;
    EXPECT_LT(since(t), 3.0);
  }

  // Statuses of camera `id` until `pred` holds or `timeout`; the last one.
  template <class Pred>
  std::optional<msg::NodeStatus> statusUntil(const std::string& id, Pred pred, std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      if (auto s = status_->wait(100ms)) {
        if (s->msg.role() != "camera" || s->msg.camera_id() != id) continue;
        seen_[id] = s->msg;
        if (pred(s->msg)) return s->msg;
      }
    }
    return std::nullopt;
  }
  static double metric(const msg::NodeStatus& s, const std::string& name) {
    const auto it = s.metrics().find(name);
    return it == s.metrics().end() ? -1 : it->second;
  }
  std::string last(const std::string& id) { return seen_.count(id) ? seen_[id].ShortDebugString() : "(no status)"; }

  std::string dir_, partition_, clip_;
  std::string site_extra_;  // rules, sinks: appended to every site written
  std::unique_ptr<bus::Participant> sub_;
  std::unique_ptr<bus::Subscriber<msg::NodeStatus>> status_;
  std::map<std::string, msg::NodeStatus> seen_;
};

// The server stops for 5 s and comes back on its port: the node goes
// OFFLINE, retries with its backoff (at most reconnect_max_s = 2 s apart),
// reconnects, frames flow again, the gap is counted; no crash. A real
// alarm_node (Fast DDS) with a camera_health rule of 2 s raises once during
// the outage and clears once after it.
TEST_F(CameraRtsp, ServerStoppedFor5sAndRestartedReconnects) {
  auto srv = std::make_unique<RtspServer>(server("rtsp1"), std::vector<std::string>{"--file", clip_});
  ASSERT_GT(srv->port(), 0) << slurp(server("rtsp1"));
  const int port = srv->port();
  site_extra_ = "rules { id: \"r_health\" kind: RULE_CAMERA_HEALTH camera: \"cam1\" timeout_s: 2 debounce_s: 0 "
                "cooldown_s: 0 }\nsinks { id: \"log\" log {} }\n";
  bus::Subscriber<msg::Frame> frames(*sub_, bus::Topic::Frames, {}, 256, bus::Channels::one("cam1"));
  bus::Subscriber<msg::Alarm> alarms(*sub_, bus::Topic::Alarms);
  auto cam = camera("cam1", {{"cam1", "rtsp://127.0.0.1:" + std::to_string(port) + "/stream"}});
  auto up = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() == msg::RUNNING && metric(s, "frames") > 15; }, 20s);
  ASSERT_TRUE(up) << last("cam1") << "\n" << slurp(log("cam1"));
  EXPECT_EQ(metric(*up, "reconnects"), 0);
  // The alarm node once the camera delivers (a camera never seen counts as
  // silent from the alarm node's first step).
  testing::Process alarm_node({bin("alarm_node"), "--config", dir_ + "/site-cam1.pbtxt", "--dds", "fastdds", "--domain",
                               std::to_string(testing::testDomain()), "--partition", partition_},
                              {}, dir_ + "/alarm.log");
  std::vector<std::pair<msg::AlarmState, double>> health;  // r_health's messages: state, seconds since the stop
  Clock::time_point stopped_at{};
  auto drainAlarms = [&] {
    while (auto a = alarms.wait(0ms))
      if (a->msg.rule_id() == "r_health")
        health.emplace_back(a->msg.state(), stopped_at == Clock::time_point{} ? -1.0 : since(stopped_at));
  };
  (void)statusUntil("cam1", [&](const msg::NodeStatus&) { drainAlarms(); return false; }, 4s);
  EXPECT_TRUE(health.empty()) << "camera health raised while frames flowed";

  srv->stop();
  const auto stopped = Clock::now();
  stopped_at = stopped;
  auto offline = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() == msg::OFFLINE; }, 6s);
  ASSERT_TRUE(offline) << last("cam1");
  const double to_offline = since(stopped);
  EXPECT_NE(offline->detail().find("reconnecting in"), std::string::npos) << offline->detail();
  while (since(stopped) < 5.0) {
    (void)frames.wait(50ms);
    drainAlarms();
  }
  while (frames.wait(0ms)) {
  }
  srv = std::make_unique<RtspServer>(server("rtsp1b"), std::vector<std::string>{"--file", clip_, "--port", std::to_string(port)});
  ASSERT_EQ(srv->port(), port) << slurp(server("rtsp1b"));
  const auto restarted = Clock::now();
  std::optional<double> first_frame_s;
  while (!first_frame_s && since(restarted) < 15.0)
    if (frames.wait(50ms)) first_frame_s = since(restarted);
  ASSERT_TRUE(first_frame_s) << "no frame within 15 s of the restart\n" << slurp(log("cam1"));
  auto back = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() == msg::RUNNING && metric(s, "gaps") >= 1; }, 5s);
  ASSERT_TRUE(back) << last("cam1");
  EXPECT_EQ(metric(*back, "reconnects"), 1);
  EXPECT_EQ(metric(*back, "gaps"), 1);
  const double gap = metric(*back, "last_gap_s");
  EXPECT_GT(gap, 5.0);
  const auto backoffs = backoffsIn(slurp(log("cam1")));
  std::cout << "[ measured ] offline " << to_offline << " s after the stop; first frame " << *first_frame_s
            << " s after the restart; gap " << gap << " s; backoffs logged: " << joined(backoffs) << "\n";
  // A retry is at most reconnect_max_s (2 s) away, and opening and probing
  // the H.264 stream takes about 0.8 s (analyzeduration 0.5 s): 2 + 0.8,
  // and 2 s more for a loaded machine.
  EXPECT_LT(*first_frame_s, 5.0);
  ASSERT_FALSE(backoffs.empty());
  for (double b : backoffs) EXPECT_LE(b, 2.0);
  EXPECT_DOUBLE_EQ(backoffs.front(), 0.5);
  // Cleared once frames are seen again (the alarm node ticks at 1 Hz).
  const auto wait_clear = Clock::now();
  while (since(wait_clear) < 5.0 && (health.empty() || health.back().first != msg::CLEARED)) {
    std::this_thread::sleep_for(100ms);
    drainAlarms();
  }
  std::this_thread::sleep_for(2s);
  drainAlarms();
  std::ostringstream seq;
  for (const auto& [state, t] : health) seq << msg::AlarmState_Name(state) << "@" << t << "s ";
  std::cout << "[ measured ] camera_health (timeout 2 s), seconds after the stop: " << seq.str() << "\n";
  const auto count = [&](msg::AlarmState st) {
    return std::count_if(health.begin(), health.end(), [&](const auto& h) { return h.first == st; });
  };
  EXPECT_EQ(count(msg::RAISED), 1) << seq.str();
  EXPECT_EQ(count(msg::CLEARED), 1) << seq.str();
  if (!health.empty()) {
    EXPECT_EQ(health.back().first, msg::CLEARED) << seq.str();
  }
  EXPECT_TRUE(alarm_node.running()) << slurp(dir_ + "/alarm.log");
  alarm_node.signal(SIGTERM);
  EXPECT_EQ(alarm_node.wait(5s), 0);
  EXPECT_TRUE(cam->running()) << "camera_node died";
  cam->signal(SIGTERM);
  EXPECT_EQ(cam->wait(5s), 0);
}

// The same picture over and over: frozen (DEGRADED) within frozen_after_s.
TEST_F(CameraRtsp, FrozenStreamIsReportedWithinItsTime) {
  RtspServer srv(server("rtsp2"), {"--file", clip_, "--frozen"});
  ASSERT_GT(srv.port(), 0) << slurp(server("rtsp2"));
  bus::Subscriber<msg::Frame> frames(*sub_, bus::Topic::Frames, {}, 256, bus::Channels::one("cam1"));
  auto cam = camera("cam1", {{"cam1", "rtsp://127.0.0.1:" + std::to_string(srv.port()) + "/stream"}}, "frozen_after_s: 2");
  const auto start = Clock::now();
  while (!frames.wait(50ms) && since(start) < 20) {
  }
  ASSERT_LT(since(start), 20) << "no frame\n" << slurp(log("cam1"));
  const auto first = Clock::now();
  auto frozen = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() == msg::DEGRADED; }, 8s);
  ASSERT_TRUE(frozen) << last("cam1");
  const double t = since(first);
  std::cout << "[ measured ] frozen reported " << t << " s after the first frame (frozen_after_s 2)\n";
  EXPECT_NE(frozen->detail().find("frozen"), std::string::npos) << frozen->detail();
  // 2 s of sameness counted from the second frame, plus a status period
  // (0.2 s) and the burst FFmpeg delivers after its probe.
  EXPECT_LT(t, 3.5);
  EXPECT_GT(metric(*frozen, "fps"), 0) << "frames still flow";
  cam->signal(SIGTERM);
  EXPECT_EQ(cam->wait(5s), 0);
}

// A live stream of the same setup is not frozen.
TEST_F(CameraRtsp, LiveStreamIsNotFrozen) {
  RtspServer srv(server("rtsp2b"), {"--file", clip_});
  ASSERT_GT(srv.port(), 0) << slurp(server("rtsp2b"));
  auto cam = camera("cam1", {{"cam1", "rtsp://127.0.0.1:" + std::to_string(srv.port()) + "/stream"}}, "frozen_after_s: 1");
  auto up = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() == msg::RUNNING && metric(s, "frames") > 0; }, 20s);
  ASSERT_TRUE(up) << last("cam1");
  auto degraded = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() != msg::RUNNING; }, 5s);
  EXPECT_FALSE(degraded) << degraded->ShortDebugString();
  cam->signal(SIGTERM);
  EXPECT_EQ(cam->wait(5s), 0);
}

// A server that accepts the connection and never answers: no hang, OFFLINE
// with a clear message, retries with a doubling backoff.
TEST_F(CameraRtsp, SilentServerTimesOutAndRetriesWithBackoff) {
  RtspServer srv(server("rtsp3"), {"--silent"});
  ASSERT_GT(srv.port(), 0) << slurp(server("rtsp3"));
  auto cam = camera("cam1", {{"cam1", "rtsp://127.0.0.1:" + std::to_string(srv.port()) + "/stream"}});
  auto offline = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() == msg::OFFLINE; }, 10s);
  ASSERT_TRUE(offline) << last("cam1") << "\n" << slurp(log("cam1"));
  EXPECT_NE(offline->detail().find("cannot open"), std::string::npos) << offline->detail();
  EXPECT_NE(offline->detail().find("no answer within 2.00 s"), std::string::npos) << offline->detail();
  expectBackoffThenCleanStop(*cam, "a silent server");
}

// A server that sets the session up and sends no frame (but the one it
// needs to describe the stream, before PLAY): no hang,
// OFFLINE, retries with a doubling backoff.
TEST_F(CameraRtsp, ServerWithoutMediaTimesOutAndRetriesWithBackoff) {
  RtspServer srv(server("rtsp3b"), {"--file", clip_, "--no-media"});
  ASSERT_GT(srv.port(), 0) << slurp(server("rtsp3b"));
  auto cam = camera("cam1", {{"cam1", "rtsp://127.0.0.1:" + std::to_string(srv.port()) + "/stream"}});
  auto offline = statusUntil("cam1", [](const msg::NodeStatus& s) { return s.state() == msg::OFFLINE; }, 10s);
  ASSERT_TRUE(offline) << last("cam1") << "\n" << slurp(log("cam1"));
  std::cout << "[ measured ] without media: " << offline->detail() << "\n";
  // FFmpeg opens it (DESCRIBE, SETUP, PLAY are answered) and then reads
  // nothing; on a loaded machine its probe may give up first.
  EXPECT_TRUE(offline->detail().find("stream stopped after 0 frames (ended, or no frame within 2.00 s)") !=
                  std::string::npos ||
              offline->detail().find("cannot open") != std::string::npos)
      << offline->detail();
  expectBackoffThenCleanStop(*cam, "a server without media");
}

// Wrong credentials and a wrong path: OFFLINE, retries with backoff, and
// the password is in no log and no status (user:***@); the right ones work.
TEST_F(CameraRtsp, WrongPathAndCredentialsAreClearAndNeverShowThePassword) {
  RtspServer srv(server("rtsp4"), {"--file", clip_, "--user", "bob", "--password", "s3cretPw"});
  ASSERT_GT(srv.port(), 0) << slurp(server("rtsp4"));
  const std::string at = "@127.0.0.1:" + std::to_string(srv.port());
  const std::vector<std::pair<std::string, std::string>> cams = {{"badpw", "rtsp://bob:wrongPw" + at + "/stream"},
                                                                 {"badpath", "rtsp://bob:s3cretPw" + at + "/nope"},
                                                                 {"good", "rtsp://bob:s3cretPw" + at + "/stream"}};
  auto badpw = camera("badpw", cams);
  auto badpath = camera("badpath", cams);
  auto good = camera("good", cams);
  for (const std::string id : {"badpw", "badpath"}) {
    auto s = statusUntil(id, [](const msg::NodeStatus& st) { return st.state() == msg::OFFLINE; }, 10s);
    ASSERT_TRUE(s) << id << ": " << last(id);
    EXPECT_NE(s->detail().find("cannot open"), std::string::npos) << s->detail();
    EXPECT_NE(s->detail().find("rtsp://bob:***@127.0.0.1"), std::string::npos) << s->detail();
  }
  auto ok = statusUntil("good", [](const msg::NodeStatus& st) { return st.state() == msg::RUNNING && metric(st, "frames") > 0; }, 20s);
  ASSERT_TRUE(ok) << last("good") << "\n" << slurp(log("good"));
  EXPECT_NE(ok->detail().find("rtsp://bob:***@127.0.0.1"), std::string::npos) << ok->detail();
  std::this_thread::sleep_for(3s);
  // Every status seen until now and every log: no password.
  auto more = statusUntil("badpw", [](const msg::NodeStatus&) { return false; }, 1s);
  for (const auto& [id, st] : seen_) {
    EXPECT_EQ(st.ShortDebugString().find("s3cretPw"), std::string::npos) << st.ShortDebugString();
    EXPECT_EQ(st.ShortDebugString().find("wrongPw"), std::string::npos) << st.ShortDebugString();
  }
  for (const std::string id : {"badpw", "badpath", "good"}) {
    const std::string text = slurp(log(id));
    EXPECT_EQ(text.find("s3cretPw"), std::string::npos) << id << ":\n" << text;
    EXPECT_EQ(text.find("wrongPw"), std::string::npos) << id << ":\n" << text;
  }
  for (const std::string id : {"badpw", "badpath"}) {
    const auto backoffs = backoffsIn(slurp(log(id)));
    std::cout << "[ measured ] " << id << " backoffs: " << joined(backoffs) << "\n";
    ASSERT_GE(backoffs.size(), 3u) << slurp(log(id));
    EXPECT_DOUBLE_EQ(backoffs[0], 0.5);
    EXPECT_DOUBLE_EQ(backoffs[1], 1.0);
    EXPECT_DOUBLE_EQ(backoffs[2], 2.0);
  }
  for (auto* p : {badpw.get(), badpath.get(), good.get()}) {
    p->signal(SIGTERM);
    EXPECT_EQ(p->wait(5s), 0);
  }
}

}  // namespace
}  // namespace panoptes
