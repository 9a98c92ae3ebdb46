// The subscriber's sequence bookkeeping (panoptes/bus/typed.hpp): gaps and
// restarts per key and writer, and memory that does not grow for ever.
#include <gtest/gtest.h>

#include <string>

#include "panoptes/bus/typed.hpp"

namespace panoptes::bus {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

TEST(SequenceTracker, CountsGapsAndRestartsPerKeyAndWriter) {
  SequenceTracker s;
  bool restarted = false;
  EXPECT_EQ(s.observe("cam1", 1, 5, &restarted, kSecond), 0u);  // first seen: nothing before counts
  EXPECT_EQ(s.observe("cam1", 1, 6, &restarted, kSecond), 0u);
  EXPECT_EQ(s.observe("cam1", 1, 9, &restarted, kSecond), 2u);
  EXPECT_EQ(s.observe("cam1", 2, 1, &restarted, kSecond), 0u);  // another writer of the key
  EXPECT_EQ(s.observe("cam1", 1, 1, &restarted, kSecond), 0u);
  EXPECT_TRUE(restarted);
  s.forget("cam1");
  EXPECT_EQ(s.size(), 0u);
}

TEST(SequenceTracker, ForgetsWhatWasSilentAndStaysWithinItsBound) {
  SequenceTracker s(10 * kSecond, 100);
  // A rogue writer invents 1000 keys within a second: at most 100 are kept,
  // the longest silent dropped first; a key seen throughout stays.
  for (int i = 0; i < 1000; ++i) {
    s.observe("cam1", 1, static_cast<std::uint64_t>(i + 1), nullptr, kSecond + i);
    s.observe("fake" + std::to_string(i), 9, 1, nullptr, kSecond + i);
    ASSERT_LE(s.size(), 100u);
  }
  EXPECT_EQ(s.observe("cam1", 1, 1001, nullptr, 2 * kSecond), 0u) << "cam1 was kept: its next sample is in order";
  EXPECT_EQ(s.observe("cam1", 1, 1003, nullptr, 2 * kSecond), 1u);
  // Twelve seconds later everything silent for more than 10 s is gone.
  s.observe("cam1", 1, 1004, nullptr, 14 * kSecond);
  EXPECT_EQ(s.size(), 1u);
  // A writer silent for longer than that starts afresh: its gap is not ours.
  EXPECT_EQ(s.observe("cam2", 3, 10, nullptr, 14 * kSecond), 0u);
  EXPECT_EQ(s.observe("cam2", 3, 50, nullptr, 30 * kSecond), 0u);
}

}  // namespace
}  // namespace panoptes::bus
