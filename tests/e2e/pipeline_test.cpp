// End to end: the whole system as real processes (4 camera nodes on Cyclone
// DDS rendering the standard scenario live, 4 trackers, fusion and alarms on
// Fast DDS), observed from outside over the bus and checked against the
// simulator's ground truth: 3-D positions of the walkers and the alarms the
// scenario's events must raise.
#include <fstream>

#include <gtest/gtest.h>

#include "e2e/e2e_support.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

TEST(Pipeline, StandardScenarioTracksWalkersIn3DAndRaisesTheExpectedAlarms) {
  // How much of the scenario to run: long enough for the first crossings,
  // zone entries and the runner (26 s), short enough for CI.
  const double kScenarioSeconds = std::getenv("PANOPTES_E2E_SECONDS") ? std::atof(std::getenv("PANOPTES_E2E_SECONDS")) : 30.0;
  const std::string dir = ::testing::TempDir() + "/pipeline-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const Nanos start = wallNs() + 5 * kNsPerSecond;  // frame 0, on every camera
  const std::string site = e2e::writeSite(dir, start);
  ASSERT_FALSE(site.empty()) << "panoptes_site failed; log in " << dir;
  const std::string partition = testing::uniquePartition();
  e2e::Observer observer(partition, false);
  e2e::Pipeline pipeline(dir, site, partition);
  pipeline.startAll();
  std::string why;
  ASSERT_TRUE(e2e::waitReady(observer, 10, 60s, &why)) << "the pipeline did not come up within 60 s (" << why
                                                       << "); logs in " << dir;
  // Checked from 2 s after the pipeline is up (background models warm up):
  // on a loaded machine the nodes may take seconds to start.
  const double from_s = std::max(2.0, e2e::scenarioSeconds(wallNs(), start) + 2.0);
  std::printf("e2e: pipeline up at scenario %.2f s\n", from_s - 2.0);
  ASSERT_LT(from_s, kScenarioSeconds - 15) << "the nodes took too long to start (machine overloaded?)";
  const Nanos end = start + fromSeconds(kScenarioSeconds);
  while (wallNs() < end + kNsPerSecond) {
    std::this_thread::sleep_for(200ms);
    const auto dead = pipeline.dead();
    ASSERT_TRUE(dead.empty()) << dead.front() << " died; logs in " << dir;
  }
  observer.with([&](const e2e::Observed& run) {
    EXPECT_EQ(run.status.size(), 10u) << "nodes seen on the status topic";
    for (const auto& [id, s] : run.status) EXPECT_NE(s.state(), msg::OFFLINE) << id << ": " << s.detail();
  });
  const auto unclean = pipeline.stopAll();
  EXPECT_TRUE(unclean.empty()) << unclean.front() << " did not stop cleanly; logs in " << dir;

  // Ground truth from the same scenario the cameras rendered.
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  ASSERT_TRUE(world) << error;
  const e2e::Observed run = observer.snapshot();

  const eval::Accuracy acc = e2e::accuracy(run.targets, *world, start, from_s, kScenarioSeconds + 1);
  ASSERT_GT(acc.steps, static_cast<long>((kScenarioSeconds - from_s) * 10)) << "Targets3D steps received: fusion below 10 Hz";
  e2e::print("e2e 3-D", acc);
  // Measured on a loaded 2-core machine (CI and a run beside a build):
  // RMSE 0.14 m, recall 0.99, MODA 0.91 (before the tracker's hidden
  // targets coasted and before targets outside the area were left out of
  // the false positives: RMSE 0.20 m, MODA 0.02-0.68). The thresholds leave
  // room for load; they catch a broken stage (no targets, wrong
  // calibration, vendors not talking, a flood of false targets).
  EXPECT_LT(acc.rmse_m, 0.25);
  EXPECT_GT(acc.recall, 0.85);
  EXPECT_GT(acc.moda, 0.60);

  // Alarms: each expected event of the window that names a rule raises an
  // alarm of that rule within its debounce plus a margin.
  const e2e::AlarmMatch alarms = e2e::matchAlarms(*world, run.alarms, start, kScenarioSeconds, from_s);
  e2e::print("e2e alarms", alarms);
  std::printf("e2e alarms: %zu alarm messages\n", run.alarms.size());
  // 5 events with the pipeline up at ~3 s; fewer when it came up late.
  ASSERT_GT(alarms.expected, 0);
  EXPECT_GE(alarms.found, alarms.expected - 1) << "at most one expected alarm may be missed (tracker output is not ground truth)";

  // The JSON-lines sink wrote the alarms too.
  std::ifstream jsonl(dir + "/alarms.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(jsonl, line)) ++lines;
  EXPECT_GT(lines, 0) << "the jsonl sink wrote nothing";
}

}  // namespace
}  // namespace panoptes
