// Each node executable starts, joins the bus, publishes NodeStatus at 1 Hz,
// and exits cleanly within 1 s of SIGTERM (or SIGINT), on both vendors.
#include <cstdio>
#include <map>
#include <thread>

#include <gtest/gtest.h>

#include "panoptes/bus/typed.hpp"
#include "panoptes/status.pb.h"
#include "support/bus_fixture.hpp"
#include "support/process.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

struct NodeCase {
  const char* role;
  const char* path;
  bus::Vendor vendor;
  int signal;
};

std::string caseName(const ::testing::TestParamInfo<NodeCase>& i) {
  return std::string(i.param.role) + (i.param.vendor == bus::Vendor::FastDds ? "Fast" : "Cyclone") +
         (i.param.signal == SIGINT ? "Sigint" : "Sigterm");
}

class NodeProcess : public ::testing::TestWithParam<NodeCase> {};

TEST_P(NodeProcess, PublishesStatusAndStopsWithinOneSecond) {
  const NodeCase& c = GetParam();
  const std::string partition = testing::uniquePartition();
  auto listener = testing::openParticipant(bus::Vendor::CycloneDds, partition);
  bus::Subscriber<msg::NodeStatus> status(*listener, bus::Topic::Status);

  std::vector<std::string> argv = {c.path, "--config", STANDARD_SCENARIO, "--dds", std::string(bus::vendorName(c.vendor)), "--domain",
                                   std::to_string(testing::testDomain()), "--partition", partition, "--node-id",
                                   std::string("test-") + c.role, "--log-level", "warn"};
  if (std::string(c.role) == "camera" || std::string(c.role) == "tracker") {
    argv.push_back("--camera");
    argv.push_back("cam1");
  }
  testing::Process node(argv, {}, std::string(::testing::TempDir()) + "/node-" + c.role + ".log");

  // Two status messages about 1 s apart: it reports at 1 Hz.
  std::vector<bus::Sample<msg::NodeStatus>> got;
  const auto end = std::chrono::steady_clock::now() + 15s;
  while (got.size() < 2 && std::chrono::steady_clock::now() < end)
    // Running, or degraded (a tracker without frames says so): not stopping.
    if (auto s = status.wait(100ms); s && s->msg.state() != msg::STOPPING) got.push_back(std::move(*s));
  ASSERT_EQ(got.size(), 2u) << c.role << " published no status";
  EXPECT_EQ(got[0].msg.node_id(), std::string("test-") + c.role);
  EXPECT_EQ(got[0].msg.role(), c.role);
  EXPECT_EQ(got[0].msg.pid(), static_cast<std::uint32_t>(node.pid()));
  EXPECT_GT(got[0].msg.rss_bytes(), 0u);
  const double gap_s = static_cast<double>(got[1].msg.time_ns() - got[0].msg.time_ns()) * 1e-9;
  EXPECT_NEAR(gap_s, 1.0, 0.25);

  const auto t0 = std::chrono::steady_clock::now();
  node.signal(c.signal);
  auto code = node.wait(3s);
  const auto took = std::chrono::steady_clock::now() - t0;
  ASSERT_TRUE(code.has_value()) << c.role << " did not exit within 3 s of the signal";
  EXPECT_EQ(*code, 0);
  EXPECT_LT(took, 1s) << c.role << " took " << std::chrono::duration<double>(took).count() << " s to stop";

  // Its last word is STOPPING.
  bool stopping = false;
  while (auto s = status.wait(300ms))
    if (s->msg.state() == msg::STOPPING) stopping = true;
  EXPECT_TRUE(stopping);
}

const NodeCase kCases[] = {
    {"camera", CAMERA_NODE, bus::Vendor::CycloneDds, SIGTERM}, {"camera", CAMERA_NODE, bus::Vendor::FastDds, SIGINT},
    {"tracker", TRACKER_NODE, bus::Vendor::CycloneDds, SIGINT}, {"tracker", TRACKER_NODE, bus::Vendor::FastDds, SIGTERM},
    {"fusion", FUSION_NODE, bus::Vendor::CycloneDds, SIGTERM},  {"fusion", FUSION_NODE, bus::Vendor::FastDds, SIGINT},
    {"alarm", ALARM_NODE, bus::Vendor::CycloneDds, SIGINT},     {"alarm", ALARM_NODE, bus::Vendor::FastDds, SIGTERM},
};
INSTANTIATE_TEST_SUITE_P(Nodes, NodeProcess, ::testing::ValuesIn(kCases), caseName);

// A node SIGKILLed and started again is heard again, by a reader that lived
// through it, at once: by its third status at the latest (it sends one when
// it starts, then one a second), every time. A dead process leaves transport
// state behind; through Fast DDS 2.9.1's shared memory the restarted node
// was heard only at its 3rd to 5th status (2-4.4 s), and once, in the fault
// e2e test, never (deploy/dds/fastdds-loopback.xml, docs/dds.md).
class NodeRestart : public ::testing::TestWithParam<bus::Vendor> {};

TEST_P(NodeRestart, AKilledNodeIsHeardAgainByItsThirdStatus) {
  const bus::Vendor vendor = GetParam();
  const std::string partition = testing::uniquePartition();
  auto listener = testing::openParticipant(vendor, partition);
  bus::Subscriber<msg::NodeStatus> status(*listener, bus::Topic::Status);
  const std::string log = std::string(::testing::TempDir()) + "/node-restart.log";
  const std::vector<std::string> argv = {FUSION_NODE, "--config", STANDARD_SCENARIO, "--dds",
                                         std::string(bus::vendorName(vendor)), "--domain",
                                         std::to_string(testing::testDomain()), "--partition", partition,
                                         "--node-id", "test-restart", "--log-level", "warn"};
  constexpr int kStarts = 6;
  std::vector<std::uint64_t> first_heard;  // the sequence number of each start's first status heard (0: none)
  std::string seen;
  for (int i = 0; i < kStarts; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    testing::Process node(argv, {}, log);
    std::uint64_t seq = 0;
    while (!seq && std::chrono::steady_clock::now() < t0 + 8s)
      if (auto s = status.wait(50ms); s && s->msg.pid() == static_cast<std::uint32_t>(node.pid())) seq = s->info.seq;
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    first_heard.push_back(seq);
    char one[48];
    std::snprintf(one, sizeof one, " #%llu at %.2f s", static_cast<unsigned long long>(seq), took);
    seen += seq ? one : " none in 8 s";
    node.signal(SIGKILL);
    ASSERT_TRUE(node.wait(5s).has_value()) << "the node did not die of SIGKILL";
    std::this_thread::sleep_for(300ms);
  }
  std::printf("%s: first status heard of each start:%s\n", std::string(bus::vendorName(vendor)).c_str(), seen.c_str());
  for (int i = 0; i < kStarts; ++i) {
    EXPECT_NE(first_heard[i], 0u) << "start " << i + 1 << " was never heard";
    EXPECT_LE(first_heard[i], 3u) << "start " << i + 1 << " was heard only at its status #" << first_heard[i];
  }
}

INSTANTIATE_TEST_SUITE_P(Vendors, NodeRestart, ::testing::Values(bus::Vendor::FastDds, bus::Vendor::CycloneDds),
                         [](const auto& i) { return i.param == bus::Vendor::FastDds ? "Fast" : "Cyclone"; });

// Bad flags and bad configs are refused with exit code 2 and a message.
TEST(NodeFlags, BadInputIsRefusedWithExitCode2) {
  const std::string log = std::string(::testing::TempDir()) + "/badflags.log";
  auto run = [&](std::vector<std::string> argv) {
    testing::Process p(std::move(argv), {}, log);
    return p.wait(10s);
  };
  EXPECT_EQ(run({TRACKER_NODE, "--bogus"}), 2);
  EXPECT_EQ(run({TRACKER_NODE, "--config", STANDARD_SCENARIO}), 2) << "--camera is required";
  EXPECT_EQ(run({TRACKER_NODE, "--config", STANDARD_SCENARIO, "--camera", "cam9"}), 2) << "unknown camera";
  EXPECT_EQ(run({FUSION_NODE}), 2) << "--config is required";
  EXPECT_EQ(run({FUSION_NODE, "--config", "/nonexistent.pbtxt"}), 2);
  EXPECT_EQ(run({FUSION_NODE, "--config", STANDARD_SCENARIO, "--dds", "opendds"}), 2);
  EXPECT_EQ(run({FUSION_NODE, "--log-level", "loud"}), 2);
  EXPECT_EQ(run({FUSION_NODE, "--help"}), 0);
}

}  // namespace
}  // namespace panoptes
