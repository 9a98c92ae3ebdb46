// The whole pipeline on a secured site (issue 12): the ten node processes,
// all on one vendor (a secure site is single-vendor), each joining with its
// own certificate and permissions from deploy/security/provision.sh, the
// test's observer with the operator's. The same scenario runs twice in
// this test, once plain and once secured, both on the same vendor: the
// secured run must give the standard run's figures (accuracy, alarms), and
// the latency cost of the encryption is printed against the plain run of
// the same test (a noisy machine: the ratio is what to read).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "e2e_support.hpp"
#include "support/process.hpp"

namespace panoptes {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr double kScenarioSeconds = 25;

struct PipelineRun {
  e2e::Observed seen;
  Nanos start = 0;
  double from_s = 0;
  bool ok = false;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p / 100 * static_cast<double>(v.size())))];
}

// Capture time -> the observer's receipt of the step, in ms.
std::vector<double> latencies(const e2e::Observed& seen) {
  std::vector<double> ms;
  for (const auto& t : seen.targets)
    if (t.msg.time_ns() > 0) ms.push_back(static_cast<double>(t.receive_ns - t.msg.time_ns()) / 1e6);
  return ms;
}

PipelineRun runPipeline(const std::string& name, bool secured, const std::string& vendor) {
  PipelineRun r;
  const std::string dir = ::testing::TempDir() + "/" + name + "-" + std::to_string(getpid());
  fs::create_directories(dir);
  r.start = wallNs() + 5 * kNsPerSecond;
  const std::string site = e2e::writeSite(dir, r.start);
  EXPECT_FALSE(site.empty()) << "panoptes_site failed; log in " << dir;
  if (site.empty()) return r;
  bus::ParticipantOptions o;
  o.vendor = *bus::parseVendor(vendor);
  o.domain_id = testing::testDomain();
  o.partition = testing::uniquePartition() + "-" + name;
  if (secured) {
    testing::Process p({std::string(SOURCE_DIR) + "/deploy/security/provision.sh", "--site", site, "--out", dir + "/security",
                        "--days", "2", "--panoptes", e2e::bin("panoptes")},
                       {}, dir + "/provision.log");
    EXPECT_EQ(p.wait(60s), 0) << "provision.sh failed; " << dir << "/provision.log";
    std::ofstream(site, std::ios::app) << "\ndds { vendor: \"" << vendor << "\" security_dir: \"security\" }\n";
    const std::string sec = dir + "/security";
    o.security = bus::ParticipantOptions::Security::provisioned(sec, sec + "/operator");
  }
  e2e::Observer observer(bus::Participant::open(o), false);
  e2e::Pipeline pipeline(dir, site, o.partition);
  for (const char* role : {"camera", "tracker", "fusion", "alarm"}) pipeline.vendorOf(role, vendor);
  pipeline.startAll();
  std::string why;
  const bool up = e2e::waitReady(observer, 10, 60s, &why);
  EXPECT_TRUE(up) << name << ": the pipeline did not come up within 60 s (" << why << "); logs in " << dir;
  if (!up) return r;
  r.from_s = std::max(2.0, e2e::scenarioSeconds(wallNs(), r.start) + 2.0);
  EXPECT_LT(r.from_s, kScenarioSeconds - 12) << "the nodes took too long to start (machine overloaded?)";
  r.ok = e2e::runUntil(pipeline, r.start + fromSeconds(kScenarioSeconds) + kNsPerSecond);
  r.seen = observer.snapshot();
  const auto unclean = pipeline.stopAll();
  EXPECT_TRUE(unclean.empty()) << unclean.front() << " did not stop cleanly; logs in " << dir;
  if (secured) {
    std::ifstream log(dir + "/tracker-cam1.log");
    const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("DDS-Security as tracker-cam1"), std::string::npos) << "the tracker did not join secured";
  }
  return r;
}

void securedAgainstPlain(const std::string& vendor) {
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  ASSERT_TRUE(world) << error;
  const PipelineRun plain = runPipeline("plain-" + vendor, false, vendor);
  ASSERT_TRUE(plain.ok);
  const PipelineRun secured = runPipeline("secured-" + vendor, true, vendor);
  ASSERT_TRUE(secured.ok);
  e2e::expectStandardRun(("plain (" + vendor + ")").c_str(), plain.seen, *world, plain.start, plain.from_s, kScenarioSeconds);
  e2e::expectStandardRun(("secured (" + vendor + ")").c_str(), secured.seen, *world, secured.start, secured.from_s,
                         kScenarioSeconds);
  const auto a = latencies(plain.seen), b = latencies(secured.seen);
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  std::printf("%s: capture -> Targets3D at the observer, ms: plain p50 %.1f p99 %.1f (%zu steps); secured p50 %.1f "
              "p99 %.1f (%zu steps); secured / plain p50 %.2f, p99 %.2f\n",
              vendor.c_str(), percentile(a, 50), percentile(a, 99), a.size(), percentile(b, 50), percentile(b, 99),
              b.size(), percentile(b, 50) / percentile(a, 50), percentile(b, 99) / percentile(a, 99));
}

TEST(SecuredPipeline, CycloneGivesTheStandardFiguresAndItsLatencyCostIsMeasured) { securedAgainstPlain("cyclonedds"); }

// Disabled until 2026-12-18 (docs/dds.md, "DDS-Security"): while the Fast
// DDS profile carried shared memory beside UDP, eleven secured participants
// started together on a loaded 2-core host left one pair without data for
// good in 3 of 5 runs (the observer never heard tracker-cam1, or a camera's
// tracks never reached fusion); with UDP only, 5 of 5 passed.
TEST(SecuredPipeline, FastDdsGivesTheStandardFiguresAndItsLatencyCostIsMeasured) {
  securedAgainstPlain("fastdds");
}

}  // namespace
}  // namespace panoptes
