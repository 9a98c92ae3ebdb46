// End to end: the whole system as real processes (4 camera nodes on Cyclone
// DDS rendering the standard scenario live, 4 trackers, fusion and alarms on
// Fast DDS), observed from outside over the bus and checked against the
// simulator's ground truth: 3-D positions of the walkers and the alarms the
// scenario's events must raise.
#include <algorithm>
#include <filesystem>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>

#include <gtest/gtest.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "support/bus_fixture.hpp"
#include "support/process.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

std::string bin(const std::string& name) { return std::string(BIN_DIR) + "/" + name; }

struct Observed {
  std::vector<msg::Targets3D> targets;
  std::vector<msg::Alarm> alarms;
  std::map<std::string, msg::NodeStatus> status;
};

TEST(Pipeline, StandardScenarioTracksWalkersIn3DAndRaisesTheExpectedAlarms) {
  // How much of the scenario to run: long enough for the first crossings,
  // zone entries and the runner (26 s), short enough for CI.
  const double kScenarioSeconds = std::getenv("PANOPTES_E2E_SECONDS") ? std::atof(std::getenv("PANOPTES_E2E_SECONDS")) : 30.0;
  const std::string dir = ::testing::TempDir() + "/pipeline-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string site = dir + "/site.pbtxt";
  const Nanos start = wallNs() + 5 * kNsPerSecond;  // frame 0, on every camera
  {
    testing::Process p({bin("panoptes_site"), "--standard", "--out", site, "--start-ns", std::to_string(start),
                        "--sink-jsonl", dir + "/alarms.jsonl"},
                       {}, dir + "/site.log");
    ASSERT_EQ(p.wait(30s), 0) << "panoptes_site failed";
  }
  const std::string partition = testing::uniquePartition();
  const std::string domain = std::to_string(testing::testDomain());
  auto observer = testing::openParticipant(bus::Vendor::CycloneDds, partition);
  Observed run;
  std::mutex mutex;
  bus::Subscriber<msg::Targets3D> targets(*observer, bus::Topic::Targets3D, [&](bus::Sample<msg::Targets3D>&& s) {
    std::lock_guard lock(mutex);
    run.targets.push_back(std::move(s.msg));
  });
  bus::Subscriber<msg::Alarm> alarms(*observer, bus::Topic::Alarms, [&](bus::Sample<msg::Alarm>&& s) {
    std::lock_guard lock(mutex);
    run.alarms.push_back(std::move(s.msg));
  });
  bus::Subscriber<msg::NodeStatus> status(*observer, bus::Topic::Status, [&](bus::Sample<msg::NodeStatus>&& s) {
    std::lock_guard lock(mutex);
    if (s.msg.state() != msg::STOPPING) run.status[s.msg.node_id()] = std::move(s.msg);
  });

  auto node = [&](const std::string& exe, const std::string& dds, std::vector<std::string> extra, const std::string& log) {
    std::vector<std::string> argv = {bin(exe), "--config", site, "--dds", dds, "--domain", domain, "--partition", partition};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<testing::Process>(argv, std::vector<std::string>{}, dir + "/" + log + ".log");
  };
  std::vector<std::unique_ptr<testing::Process>> procs;
  procs.push_back(node("fusion_node", "fastdds", {}, "fusion"));
  procs.push_back(node("alarm_node", "fastdds", {}, "alarm"));
  for (const std::string cam : {"cam1", "cam2", "cam3", "cam4"}) {
    procs.push_back(node("tracker_node", "fastdds", {"--camera", cam}, "tracker-" + cam));
    procs.push_back(node("camera_node", "cyclonedds", {"--camera", cam}, "camera-" + cam));
  }
  const Nanos end = start + fromSeconds(kScenarioSeconds);
  while (wallNs() < end + kNsPerSecond) {
    std::this_thread::sleep_for(200ms);
    for (auto& p : procs) ASSERT_TRUE(p->running()) << "a node died; logs in " << dir;
  }
  {
    std::lock_guard lock(mutex);
    EXPECT_EQ(run.status.size(), 10u) << "nodes seen on the status topic";
    for (const auto& [id, s] : run.status) EXPECT_NE(s.state(), msg::OFFLINE) << id << ": " << s.detail();
  }
  for (auto& p : procs) p->signal(SIGTERM);
  for (auto& p : procs) EXPECT_EQ(p->wait(5s), 0) << "a node did not stop cleanly; logs in " << dir;

  // Ground truth from the same scenario the cameras rendered.
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  ASSERT_TRUE(world) << error;
  std::lock_guard lock(mutex);

  // 3-D: per step, confirmed targets matched greedily to walkers inside the
  // area within 0.5 m (the multi-view pedestrian benchmarks' threshold).
  double se = 0;
  long matched = 0, gt_total = 0, false_pos = 0, steps = 0;
  for (const auto& m : run.targets) {
    const double t = toSeconds(m.time_ns() - start);
    const int frame = static_cast<int>(std::lround(t * world->fps()));
    if (frame < 30 || frame >= world->frameCount()) continue;  // the first 2 s: background models warm up
    ++steps;
    const auto gt = world->groundTruth(frame);
    std::vector<cv::Point2d> truth;
    for (const auto& w : gt.walkers)
      if (w.present) truth.emplace_back(w.position.x, w.position.y);
    std::vector<bool> used(truth.size(), false);
    gt_total += static_cast<long>(truth.size());
    for (const auto& x : m.targets()) {
      if (x.state() != msg::TARGET_CONFIRMED && x.state() != msg::TARGET_COASTING) continue;
      double best = 0.5;
      int bi = -1;
      for (std::size_t i = 0; i < truth.size(); ++i) {
        const double d = std::hypot(truth[i].x - x.position().x(), truth[i].y - x.position().y());
        if (!used[i] && d < best) { best = d; bi = static_cast<int>(i); }
      }
      if (bi < 0) { ++false_pos; continue; }
      used[static_cast<std::size_t>(bi)] = true;
      ++matched;
      se += best * best;
    }
  }
  ASSERT_GT(steps, static_cast<long>(kScenarioSeconds * 10)) << "Targets3D steps received: fusion below 10 Hz";
  const double rmse = matched ? std::sqrt(se / static_cast<double>(matched)) : 1e9;
  const double recall = gt_total ? static_cast<double>(matched) / static_cast<double>(gt_total) : 0;
  const double moda = gt_total ? 1.0 - static_cast<double>((gt_total - matched) + false_pos) / static_cast<double>(gt_total) : 0;
  std::printf("e2e 3-D: %ld steps, RMSE %.3f m, recall %.3f, MODA %.3f, false positives %ld\n", steps, rmse, recall, moda,
              false_pos);
  // Thresholds from measured runs of this test on a loaded 2-core machine
  // (RMSE 0.20-0.21 m, recall 0.95, MODA 0.02 with the tracker's many false
  // tracks): they catch a broken stage (no targets, wrong calibration,
  // vendors not talking, a flood of false targets) without flaking.
  EXPECT_LT(rmse, 0.30);
  EXPECT_GT(recall, 0.75);
  EXPECT_GT(moda, -0.40);

  // Alarms: each expected event of the window that names a rule raises an
  // alarm of that rule within its debounce plus a margin.
  int expected = 0, found = 0;
  for (const auto& e : world->expectedEvents()) {
    if (e.rule_id.empty() || e.kind == "zone_exit" || e.time_s + 3.0 > kScenarioSeconds) continue;
    ++expected;
    const Nanos at = start + fromSeconds(e.time_s);
    const bool hit = std::any_of(run.alarms.begin(), run.alarms.end(), [&](const msg::Alarm& a) {
      return a.rule_id() == e.rule_id && a.state() == msg::RAISED && a.time_ns() > at - kNsPerSecond &&
             a.time_ns() < at + 3 * kNsPerSecond;
    });
    if (hit) ++found;
    else std::printf("missed: %s %s walker %u at %.2f s\n", e.kind.c_str(), e.rule_id.c_str(), e.walker_id, e.time_s);
  }
  std::printf("e2e alarms: %d of %d expected events raised their alarm; %zu alarm messages\n", found, expected,
              run.alarms.size());
  ASSERT_GT(expected, 3);
  EXPECT_GE(found, expected - 1) << "at most one expected alarm may be missed (tracker output is not ground truth)";

  // The JSON-lines sink wrote the alarms too.
  std::ifstream jsonl(dir + "/alarms.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(jsonl, line)) ++lines;
  EXPECT_GT(lines, 0) << "the jsonl sink wrote nothing";
}

}  // namespace
}  // namespace panoptes
