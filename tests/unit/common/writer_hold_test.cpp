// WriterHold: the first writer of a key holds it until it stops or falls
// silent; others are refused meanwhile.
#include "panoptes/common/writer_hold.hpp"

#include <gtest/gtest.h>

namespace panoptes {
namespace {

constexpr Nanos kMs = kNsPerMs;

TEST(WriterHold, TheFirstWriterHoldsItsKeyWhileItSpeaks) {
  WriterHold h(2000 * kMs);
  EXPECT_TRUE(h.admit("cam1", 11, 0));
  EXPECT_FALSE(h.admit("cam1", 22, 100 * kMs)) << "a second writer while the first is alive";
  EXPECT_TRUE(h.admit("cam1", 11, 1900 * kMs));
  EXPECT_FALSE(h.admit("cam1", 22, 3800 * kMs)) << "1.9 s after the holder's last frame: still held";
  EXPECT_TRUE(h.admit("cam2", 22, 3800 * kMs)) << "keys are held apart";
  EXPECT_EQ(h.holder("cam1"), 11u);
}

TEST(WriterHold, ASilentHolderLosesItsKeyToTheNextWriter) {
  WriterHold h(2000 * kMs);
  EXPECT_TRUE(h.admit("cam1", 11, 0));
  EXPECT_TRUE(h.admit("cam1", 22, 2000 * kMs)) << "a restarted node: its new writer after the hold";
  EXPECT_EQ(h.holder("cam1"), 22u);
  EXPECT_FALSE(h.admit("cam1", 11, 2100 * kMs)) << "and the old one is now the stranger";
}

TEST(WriterHold, ALastWordFreesTheKeyAtOnce) {
  WriterHold h(2000 * kMs);
  EXPECT_TRUE(h.admit("alarm", 11, 0));
  EXPECT_TRUE(h.admit("alarm", 11, 10 * kMs, true));  // STOPPING
  EXPECT_TRUE(h.admit("alarm", 22, 20 * kMs)) << "a clean restart is taken at once";
}

TEST(WriterHold, AnUnknownWriterHoldsNothing) {
  WriterHold h(2000 * kMs);
  EXPECT_TRUE(h.admit("cam1", 0, 0));
  EXPECT_EQ(h.holder("cam1"), 0u);
  EXPECT_TRUE(h.admit("cam1", 33, 1 * kMs));
  EXPECT_TRUE(h.admit("cam1", 0, 2 * kMs)) << "writer 0 is taken as any other";
}

}  // namespace
}  // namespace panoptes
