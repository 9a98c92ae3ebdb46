// HeapTrim: when a node that keeps freed heap gives it back (after a
// backlog drained, and every period), and trimFreedHeap releasing what such a heap kept.
#include "panoptes/common/heap_trim.hpp"

#include <malloc.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

namespace panoptes {
namespace {

constexpr Nanos kS = kNsPerSecond;

TEST(HeapTrim, NothingToTrimWithoutABacklogWhenNotPeriodic) {
  HeapTrim t({3, 10 * kS, 0});
  for (Nanos now = 0; now < 60 * kS; now += kS / 15) EXPECT_FALSE(t.observe(now % 2, now));
  EXPECT_FALSE(t.pending());
}

TEST(HeapTrim, TrimsOnceWhenTheBacklogHasDrainedForTheCalmTime) {
  HeapTrim t({3, 10 * kS, 0});
  EXPECT_FALSE(t.observe(5, 0));  // a burst: five frames waiting
  EXPECT_TRUE(t.pending());
  EXPECT_FALSE(t.observe(2, kS));       // draining
  EXPECT_FALSE(t.observe(1, 2 * kS));   // calm from here
  EXPECT_FALSE(t.observe(0, 11 * kS));  // 9 s calm: not yet
  EXPECT_TRUE(t.observe(1, 12 * kS));   // 10 s: trim now
  EXPECT_FALSE(t.pending());
  EXPECT_FALSE(t.observe(0, 30 * kS));  // once per backlog
}

TEST(HeapTrim, ANewBacklogOrTwoWaitingRestartTheCalm) {
  HeapTrim t({3, 10 * kS, 0});
  t.observe(4, 0);
  EXPECT_FALSE(t.observe(0, kS));
  EXPECT_FALSE(t.observe(2, 8 * kS));  // not calm: two waiting
  EXPECT_FALSE(t.observe(0, 12 * kS));
  EXPECT_FALSE(t.observe(3, 15 * kS));  // another backlog
  EXPECT_FALSE(t.observe(0, 16 * kS));
  EXPECT_FALSE(t.observe(0, 25 * kS));
  EXPECT_TRUE(t.observe(0, 26 * kS));
}

TEST(HeapTrim, TrimsEveryPeriodWhileTheQueueIsShort) {
  HeapTrim t({3, 10 * kS, 60 * kS});
  EXPECT_FALSE(t.observe(0, 5 * kS));  // the period counts from the first call
  EXPECT_FALSE(t.observe(1, 64 * kS));
  EXPECT_TRUE(t.observe(1, 65 * kS));
  EXPECT_FALSE(t.observe(0, 100 * kS));
  EXPECT_FALSE(t.observe(2, 125 * kS));  // due, but two waiting: not now
  EXPECT_TRUE(t.observe(0, 126 * kS));
  EXPECT_FALSE(t.observe(0, 185 * kS));
  EXPECT_TRUE(t.observe(0, 186 * kS));
}

TEST(HeapTrim, ABacklogTrimRestartsThePeriod) {
  HeapTrim t({3, 10 * kS, 60 * kS});
  EXPECT_FALSE(t.observe(0, 0));
  EXPECT_FALSE(t.observe(6, 40 * kS));
  EXPECT_FALSE(t.observe(0, 41 * kS));
  EXPECT_TRUE(t.observe(0, 51 * kS));   // the drained backlog
  EXPECT_FALSE(t.observe(0, 61 * kS));  // not the period's due time: 60 s after 51
  EXPECT_FALSE(t.observe(0, 110 * kS));
  EXPECT_TRUE(t.observe(0, 111 * kS));
}

[[maybe_unused]] long residentBytes() {  // unused under ASan (the test that reads it is skipped)
  std::ifstream statm("/proc/self/statm");
  long size = 0, resident = 0;
  statm >> size >> resident;
  return resident * sysconf(_SC_PAGESIZE);
}

// The tracker's setting: large blocks freed stay in the heap. A burst of
// 48 frame-sized blocks, touched and freed, stays resident until the trim.
TEST(TrimFreedHeap, GivesBackWhatABurstLeftInTheHeap) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer has its own allocator";
#else
  ASSERT_EQ(mallopt(M_MMAP_THRESHOLD, 32 << 20), 1);
  ASSERT_EQ(mallopt(M_TRIM_THRESHOLD, 512 << 20), 1);
  constexpr std::size_t kFrame = 921'600, kFrames = 48;  // 640x480x3, 42 MiB
  trimFreedHeap();
  const long before = residentBytes();
  {
    std::vector<std::unique_ptr<char[]>> burst;
    for (std::size_t i = 0; i < kFrames; ++i) {
      burst.emplace_back(new char[kFrame]);
      std::memset(burst.back().get(), static_cast<int>(i), kFrame);
    }
  }
  const long kept = residentBytes();
  EXPECT_GT(kept - before, static_cast<long>(kFrames * kFrame / 2)) << "freed blocks stay resident with these thresholds";
  EXPECT_TRUE(trimFreedHeap());
  const long after = residentBytes();
  EXPECT_LT(after - before, static_cast<long>(kFrames * kFrame / 8))
      << "resident before " << before << ", after the burst " << kept << ", after the trim " << after;
#endif
}

}  // namespace
}  // namespace panoptes
