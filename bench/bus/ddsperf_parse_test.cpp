// The ddsperf output parsers, on lines ddsperf 0.10.2 printed on this machine.
#include <gtest/gtest.h>

#include "ddsperf.hpp"

namespace panoptes::benchbus {
namespace {

constexpr const char* kPingRun =
    "[24518] participant vm:24518: new (self)\n"
    "[24518] participant vm:24519: new\n"
    "[24518] 2.000  vm:24519 size 921600 mean 4157.009us min 837.204us 50% 3326.041us 90% 5548.521us 99% "
    "32428.563us max 58758.860us cnt 118\n"
    "[24518] 2.000  rss:12.7MB vcsw:3065 ivcsw:2868 ddsperf:0%+1% recvUC:7%+14%\n"
    "[24518] 3.000  vm:24519 size 921600 mean 1127.889us min 568.043us 50% 930.767us 90% 1638.371us 99% "
    "3953.311us max 9902.831us cnt 446\n"
    "[24518] 3.000  rss:12.7MB vcsw:9540 ivcsw:8641 recvUC:14%+28%\n";

TEST(BenchBusDdsperf, PingDropsTheFirstLineWhenThereAreMore) {
  const DdsperfLatency r = parseDdsperfPing(kPingRun);
  ASSERT_TRUE(r.p50_us && r.p99_us);
  EXPECT_DOUBLE_EQ(*r.p50_us, 930.767);
  EXPECT_DOUBLE_EQ(*r.p99_us, 3953.311);
  EXPECT_EQ(r.roundtrips, 446u);
  EXPECT_EQ(r.lines, 1);
  // 446 x 1127.889 us = 0.503 s in a 1 s interval: ddsperf's figures are half round trips.
  ASSERT_TRUE(r.mean_times_count_per_s);
  EXPECT_NEAR(*r.mean_times_count_per_s, 446 * 1127.889e-6, 1e-9);
}

TEST(BenchBusDdsperf, PingWeightsLinesByCountAndReadsUnits) {
  const std::string out =
      "[1] 2.000  h:2 size 100 mean 1us min 1us 50% 10.0us 90% 1us 99% 1.0ms max 1us cnt 1\n"
      "[1] 3.000  h:2 size 100 mean 1us min 1us 50% 10.0us 90% 1us 99% 1.0ms max 1us cnt 100\n"
      "[1] 4.000  h:2 size 100 mean 1us min 1us 50% 40.0us 90% 1us 99% 3.0ms max 1us cnt 300\n";
  const DdsperfLatency r = parseDdsperfPing(out);
  ASSERT_TRUE(r.p50_us && r.p99_us);
  EXPECT_DOUBLE_EQ(*r.p50_us, (10.0 * 100 + 40.0 * 300) / 400);
  EXPECT_DOUBLE_EQ(*r.p99_us, (1000.0 * 100 + 3000.0 * 300) / 400);
  EXPECT_EQ(r.lines, 2);
}

TEST(BenchBusDdsperf, PingWithoutLatencyLinesSaysSo) {
  const DdsperfLatency r = parseDdsperfPing("[1] participant vm:1: new (self)\n[1] 1.001  rss:7.2MB\n");
  EXPECT_FALSE(r.p50_us);
  EXPECT_FALSE(r.p99_us);
  EXPECT_NE(r.note.find("no latency line"), std::string::npos) << r.note;
}

TEST(BenchBusDdsperf, PingWithGarbledLineSaysSoInsteadOfCrashing) {
  const DdsperfLatency r = parseDdsperfPing("[1] 2.000 h:2 size 100 mean 1us 50% fast 99% cnt\n");
  EXPECT_FALSE(r.p50_us);
  EXPECT_NE(r.note.find("none could be read"), std::string::npos) << r.note;
}

constexpr const char* kSubRun =
    "[24476] 1.000  size 102400 total 2206 lost 0 delta 2206 lost 0 rate 2.21 kS/s 1806.87 Mb/s (0.22 kS/s "
    "180.69 Mb/s)\n"
    "[24476] 1.000  rss:9.3MB vcsw:8465 ivcsw:1721 tev:0%+2% recvUC:6%+8%\n"
    "[24476] 2.000  size 102400 total 6111 lost 0 delta 3905 lost 0 rate 3.91 kS/s 3199.19 Mb/s (0.61 kS/s "
    "500.65 Mb/s)\n"
    "[24476] 3.000  size 102400 total 12541 lost 2 delta 6430 lost 2 rate 6.43 kS/s 5265.59 Mb/s (1.25 kS/s "
    "1026.99 Mb/s)\n"
    "[24476] participant vm:24489: gone\n"
    "[24476] 4.000  size 102400 total 14622 lost 2 delta 2081 lost 0 rate 2.08 kS/s 1705.05 Mb/s (1.46 kS/s "
    "1198.04 Mb/s)\n"
    "[24476] 5.000  size 0 total 14622 lost 2 delta 0 lost 0 rate 0.00 kS/s 0.00 Mb/s (1.46 kS/s 1198.04 Mb/s)\n";

TEST(BenchBusDdsperf, SubAveragesTheFullIntervals) {
  const DdsperfThroughput r = parseDdsperfSub(kSubRun);
  ASSERT_TRUE(r.samples_per_s && r.mbytes_per_s);
  // Intervals with data: 1..4; the first and the last are partial.
  EXPECT_DOUBLE_EQ(*r.samples_per_s, (3.91 + 6.43) / 2 * 1000);
  EXPECT_DOUBLE_EQ(*r.mbytes_per_s, (3199.19 + 5265.59) / 2 / 8);
  EXPECT_EQ(r.intervals, 2);
  EXPECT_EQ(r.lost, 2u);
  EXPECT_TRUE(r.note.empty()) << r.note;
}

TEST(BenchBusDdsperf, SubWithOnePartialIntervalIsALowerBound) {
  const DdsperfThroughput r = parseDdsperfSub(
      "[1] 1.000  size 100 total 360416 lost 0 delta 360416 lost 0 rate 360.36 kS/s 288.29 Mb/s (36.04 kS/s "
      "28.83 Mb/s)\n");
  ASSERT_TRUE(r.samples_per_s);
  EXPECT_DOUBLE_EQ(*r.samples_per_s, 360360);
  EXPECT_NE(r.note.find("lower bound"), std::string::npos) << r.note;
}

TEST(BenchBusDdsperf, SubThatReceivedNothingSaysSo) {
  const DdsperfThroughput r = parseDdsperfSub(
      "[1] 1.000  size 0 total 0 lost 0 delta 0 lost 0 rate 0.00 kS/s 0.00 Mb/s (0.00 kS/s 0.00 Mb/s)\n");
  EXPECT_FALSE(r.samples_per_s);
  EXPECT_NE(r.note.find("received nothing"), std::string::npos) << r.note;
}

TEST(BenchBusDdsperf, SubWithTruncatedLineSaysSoInsteadOfCrashing) {
  const DdsperfThroughput r = parseDdsperfSub("[1] 1.000  size 100 total 5 lost 0 delta 5 lost 0 rate 3.2");
  EXPECT_FALSE(r.samples_per_s);
  EXPECT_NE(r.note.find("none could be read"), std::string::npos) << r.note;
}

}  // namespace
}  // namespace panoptes::benchbus
