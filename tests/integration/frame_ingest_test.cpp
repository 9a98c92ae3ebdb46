// Every node that takes a camera's frames (tracker_node, alarm_node for its
// snapshots, console_node for its camera grid) refuses, as a process on real
// DDS, the frames that lie (FrameGate, common/include/panoptes/common/
// frame_gate.hpp): another size than the camera's, another camera's id
// under its key, a capture time ahead of the clock, and a second writer on
// the channel while the camera's own is alive. Each refusal is counted in
// the node's status under its reason (refused.frames_*), and the camera's
// own frames go on being taken. The node runs on Fast DDS, the camera and
// the rogue on Cyclone DDS. The console takes a camera's frames only while
// a viewer watches it, so a viewer asks it for pictures all along.
#include <atomic>
#include <fstream>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "support/bus_fixture.hpp"
#include "support/files.hpp"
#include "support/process.hpp"
#include "support/site_text.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

// A zone with a snapshot rule beside cam1 (so that the alarm node takes
// cam1's frames).
const char* kRules = R"(
zones { id: "z" points { x: 0 y: 0 } points { x: 4 y: 0 } points { x: 4 y: 4 } points { x: 0 y: 4 } }
rules { id: "r_z" kind: RULE_ZONE_INTRUSION zone: "z" snapshot: true }
sinks { id: "log" log {} }
)";

struct NodeCase {
  const char* name;
  const char* binary;
  const char* node_id;
  std::vector<std::string> extra;
  bool viewer = false;  // the node takes frames only while its pictures are asked for
};

class FrameIngest : public ::testing::TestWithParam<NodeCase> {};

msg::Frame frame(const std::string& camera, std::uint32_t w, std::uint32_t h, std::uint64_t seq, Nanos capture) {
  msg::Frame f;
  f.set_camera_id(camera);
  f.set_seq(seq);
  f.set_capture_time_ns(capture);
  f.set_width(w);
  f.set_height(h);
  f.set_encoding(msg::BGR8);
  f.set_step(w * 3);
  f.set_data(std::string(static_cast<std::size_t>(w) * h * 3, '\x40'));
  return f;
}

TEST_P(FrameIngest, LyingFramesAreRefusedAndCountedByReason) {
  const NodeCase& c = GetParam();
  const std::string partition = testing::uniquePartition();
  const std::string dir = ::testing::TempDir();
  const std::string site = dir + "/frame-ingest-" + partition + ".pbtxt";
  std::ofstream(site) << testing::kStandardCam1 << kRules;

  auto others = testing::openParticipant(bus::Vendor::CycloneDds, partition);
  bus::Publisher<msg::Frame> camera(*others, bus::Topic::Frames, "cam1");  // as cam1's camera node
  bus::Publisher<msg::Frame> rogue(*others, bus::Topic::Frames, "cam1");   // a second writer on its channel
  bus::Subscriber<msg::NodeStatus> status(*others, bus::Topic::Status, {}, 256);

  std::vector<std::string> argv = {std::string(BIN_DIR) + "/" + c.binary, "--config", site, "--dds", "fastdds",
                                   "--domain", std::to_string(testing::testDomain()), "--partition", partition,
                                   "--log-level", "error", "--status-period", "0.5"};
  argv.insert(argv.end(), c.extra.begin(), c.extra.end());
  const std::string log = dir + "/frame-ingest-" + std::string(c.name) + "-" + partition + ".log";
  testing::Process node(argv, {}, log);
  // A page showing cam1: a picture asked for every 0.5 s (the console's
  // port is the one its log names).
  std::atomic<bool> done{false};
  std::thread viewer;
  if (c.viewer)
    viewer = std::thread([&] {
      static const std::string kSays = "listening on http://127.0.0.1:";
      int port = 0;
      while (!done && port == 0) {
        const std::string text = testing::slurp(log);
        if (const auto at = text.find(kSays); at != std::string::npos) port = std::atoi(text.c_str() + at + kSays.size());
        std::this_thread::sleep_for(100ms);
      }
      httplib::Client http("127.0.0.1", port);
      http.set_read_timeout(2, 0);
      while (!done) {
        http.Get("/api/cameras/cam1/frame.jpg?width=32");
        std::this_thread::sleep_for(500ms);
      }
    });
  struct Join {
    std::atomic<bool>& done;
    std::thread& t;
    ~Join() {
      done = true;
      if (t.joinable()) t.join();
    }
  } join{done, viewer};

  // The camera's own frames at 15 fps, and between them one lie of each kind.
  std::uint64_t seq = 0;
  std::map<std::string, double> refused;
  const char* kReasons[] = {"frames_shape", "frames_camera", "frames_ahead", "frames_writer"};
  auto all_counted = [&] {
    for (const char* r : kReasons)
      if (refused["refused." + std::string(r)] < 1) return false;
    return true;
  };
  const auto end = std::chrono::steady_clock::now() + 25s;
  int round = 0;
  while (std::chrono::steady_clock::now() < end && node.running() && !all_counted()) {
    const Nanos now = wallNs();
    camera.publish(frame("cam1", 640, 480, ++seq, now), "cam1", now);
    if (++round > 15) {  // after a second of the camera's frames: its writer holds the channel
      switch (round % 4) {
        case 0: camera.publish(frame("cam1", 1920, 1080, ++seq, now), "cam1", now); break;
        case 1: camera.publish(frame("cam2", 640, 480, ++seq, now), "cam1", now); break;
        case 2: camera.publish(frame("cam1", 640, 480, ++seq, now + 5 * kNsPerSecond), "cam1", now); break;
        case 3: rogue.publish(frame("cam1", 640, 480, ++seq, now), "cam1", now); break;
      }
    }
    std::this_thread::sleep_for(66ms);
    while (auto s = status.take()) {
      if (s->msg.node_id() != c.node_id) continue;
      for (const auto& [k, v] : s->msg.metrics())
        if (k.rfind("refused.frames_", 0) == 0) refused[k] = v;
    }
  }
  ASSERT_TRUE(node.running()) << c.binary << " exited; see its log in " << dir;
  for (const char* r : kReasons)
    EXPECT_GE(refused["refused." + std::string(r)], 1) << c.node_id << " counted no " << r << " refusal";
  // Each lie was sent at most once a round of four: none counted twice, and
  // the camera's own frames never counted as lies.
  for (const char* r : kReasons) EXPECT_LE(refused["refused." + std::string(r)], round / 4 + 1) << r;
  node.signal(SIGTERM);
  EXPECT_EQ(node.wait(10s), 0);
}

INSTANTIATE_TEST_SUITE_P(Nodes, FrameIngest,
                         ::testing::Values(NodeCase{"Tracker", "tracker_node", "tracker-cam1", {"--camera", "cam1"}},
                                           NodeCase{"Alarm", "alarm_node", "alarm", {}},
                                           NodeCase{"Console", "console_node", "console", {"--port", "0", "--log-level", "info"}, true}),
                         [](const ::testing::TestParamInfo<NodeCase>& i) { return std::string(i.param.name); });

}  // namespace
}  // namespace panoptes
