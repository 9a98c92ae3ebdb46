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
  ASSERT_TRUE(e2e::runUntil(pipeline, end + kNsPerSecond));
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

  const e2e::AlarmMatch alarms = e2e::expectStandardRun("e2e", run, *world, start, from_s, kScenarioSeconds);
  std::printf("e2e alarms: %zu alarm messages\n", run.alarms.size());

  // The JSON-lines sink wrote the alarms too.
  std::ifstream jsonl(dir + "/alarms.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(jsonl, line)) ++lines;
  EXPECT_GT(lines, 0) << "the jsonl sink wrote nothing";
}

}  // namespace
}  // namespace panoptes
