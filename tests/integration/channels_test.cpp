// Per-camera frame channels (bus.hpp, Channels) over real DDS participants,
// for each of the four vendor pairs: a reader of a channel gets that
// channel's frames and no other's, a reader of all channels gets them all,
// and deployment partitions still isolate deployments.
#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>

#include <gtest/gtest.h>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "support/bus_fixture.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;
using testing::VendorPair;
using testing::waitUntil;

// A small valid frame of camera `cam`; `source_index` marks who sent it.
msg::Frame frameOf(const std::string& cam, std::uint64_t seq, std::uint64_t source_index) {
  msg::Frame f;
  f.set_camera_id(cam);
  f.set_seq(seq);
  f.set_source_index(source_index);
  f.set_capture_time_ns(wallNs());
  f.set_width(32);
  f.set_height(24);
  f.set_encoding(msg::BGR8);
  f.set_data(std::string(32 * 24 * 3, static_cast<char>(seq & 0x7F)));
  return f;
}

// A frame subscriber counting what it got per (camera, sender mark).
class Counting {
 public:
  Counting(bus::Participant& p, const bus::Channels& channels)
      : sub_(p, bus::Topic::Frames,
             [this](bus::Sample<msg::Frame>&& s) {
               std::lock_guard lock(mutex_);
               ++got_[{s.msg.camera_id(), s.msg.source_index()}];
             },
             64, channels) {}
  int got(const std::string& cam, std::uint64_t mark) const {
    std::lock_guard lock(mutex_);
    auto it = got_.find({cam, mark});
    return it == got_.end() ? 0 : it->second;
  }
  int total() const {
    std::lock_guard lock(mutex_);
    int n = 0;
    for (const auto& [k, v] : got_) n += v;
    return n;
  }
  int matchedWriters() const { return sub_.matchedWriters(); }

 private:
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, std::uint64_t>, int> got_;
  bus::Subscriber<msg::Frame> sub_;
};

class Channels : public testing::ParticipantPairTest {};

constexpr int kRounds = 30;         // frames per writer, 20 ms apart
constexpr std::uint64_t kHere = 1;  // source_index of this deployment's frames

TEST_P(Channels, AReaderGetsItsChannelsOnlyAndAllGetsEveryOne) {
  bus::Publisher<msg::Frame> cam1(*pub_, bus::Topic::Frames, "cam1");
  bus::Publisher<msg::Frame> cam2(*pub_, bus::Topic::Frames, "cam2");
  bus::Publisher<msg::Frame> plain(*pub_, bus::Topic::Frames);  // no channel: the deployment's partition
  Counting only1(*sub_, bus::Channels::one("cam1"));
  Counting both(*sub_, bus::Channels::of({"cam2", "cam1", "cam2"}));
  Counting all(*sub_, bus::Channels::all());
  Counting none(*sub_, bus::Channels());

  // Matching is the filter: each writer is matched by exactly the readers
  // of its channel (once the readers that must see it have).
  ASSERT_TRUE(waitUntil([&] {
    return only1.matchedWriters() >= 1 && both.matchedWriters() >= 2 && all.matchedWriters() >= 3 &&
           none.matchedWriters() >= 1 && cam1.matchedReaders() >= 3 && cam2.matchedReaders() >= 2 &&
           plain.matchedReaders() >= 2;
  })) << "no discovery within 10 s: only1 " << only1.matchedWriters() << ", both " << both.matchedWriters() << ", all "
      << all.matchedWriters() << ", none " << none.matchedWriters();
  std::this_thread::sleep_for(300ms);  // a wrong match would show up by now too
  EXPECT_EQ(only1.matchedWriters(), 1);
  EXPECT_EQ(both.matchedWriters(), 2);
  EXPECT_EQ(all.matchedWriters(), 3);
  EXPECT_EQ(none.matchedWriters(), 1);
  EXPECT_EQ(cam1.matchedReaders(), 3) << "cam1's channel: only1, both, all";
  EXPECT_EQ(cam2.matchedReaders(), 2) << "cam2's channel: both, all";
  EXPECT_EQ(plain.matchedReaders(), 2) << "no channel: all and none";

  for (int i = 1; i <= kRounds; ++i) {
    const auto seq = static_cast<std::uint64_t>(i);
    ASSERT_TRUE(cam1.publish(frameOf("cam1", seq, kHere), "cam1", wallNs()));
    ASSERT_TRUE(cam2.publish(frameOf("cam2", seq, kHere), "cam2", wallNs()));
    ASSERT_TRUE(plain.publish(frameOf("cam3", seq, kHere), "cam3", wallNs()));
    std::this_thread::sleep_for(20ms);
  }
  // Best effort on loopback: nearly all arrive (at least 90%).
  constexpr int kMost = kRounds * 9 / 10;
  waitUntil([&] { return all.total() >= 3 * kRounds && both.total() >= 2 * kRounds; }, 2s);
  EXPECT_GE(only1.got("cam1", kHere), kMost);
  EXPECT_EQ(only1.got("cam2", kHere), 0) << "cam2's frames reached a reader of cam1's channel";
  EXPECT_EQ(only1.got("cam3", kHere), 0);
  EXPECT_GE(both.got("cam1", kHere), kMost);
  EXPECT_GE(both.got("cam2", kHere), kMost);
  EXPECT_EQ(both.got("cam3", kHere), 0);
  EXPECT_GE(all.got("cam1", kHere), kMost);
  EXPECT_GE(all.got("cam2", kHere), kMost);
  EXPECT_GE(all.got("cam3", kHere), kMost) << "a reader of all channels sees writers without one too";
  EXPECT_EQ(none.got("cam1", kHere) + none.got("cam2", kHere), 0) << "a reader of no channel got channel frames";
  EXPECT_GE(none.got("cam3", kHere), kMost);
}

// Two deployments on one domain, each with writers on channel cam1: readers
// of one never get the other's frames, on one channel or on all of them.
TEST_P(Channels, DeploymentPartitionsStillIsolate) {
  constexpr std::uint64_t kThere = 2;
  const std::string other = partition_ + "-other";
  auto pub_b = testing::openParticipant(GetParam().pub, other);
  auto sub_b = testing::openParticipant(GetParam().sub, other);
  // And a deployment without a partition (DDS's default), where "all" is
  // the pattern "frames/*" beside the default partition.
  auto sub_d = testing::openParticipant(GetParam().sub, "");

  bus::Publisher<msg::Frame> a1(*pub_, bus::Topic::Frames, "cam1");
  bus::Publisher<msg::Frame> b1(*pub_b, bus::Topic::Frames, "cam1");
  Counting a_one(*sub_, bus::Channels::one("cam1"));
  Counting a_all(*sub_, bus::Channels::all());
  Counting b_one(*sub_b, bus::Channels::one("cam1"));
  Counting b_all(*sub_b, bus::Channels::all());
  Counting d_all(*sub_d, bus::Channels::all());
  ASSERT_TRUE(waitUntil([&] {
    return a_one.matchedWriters() >= 1 && a_all.matchedWriters() >= 1 && b_one.matchedWriters() >= 1 &&
           b_all.matchedWriters() >= 1 && a1.matchedReaders() >= 2 && b1.matchedReaders() >= 2;
  })) << "no discovery within 10 s";
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(a1.matchedReaders(), 2) << "deployment A's cam1 writer matched a reader of another deployment";
  EXPECT_EQ(b1.matchedReaders(), 2) << "deployment B's cam1 writer matched a reader of another deployment";
  EXPECT_EQ(a_all.matchedWriters(), 1);
  EXPECT_EQ(b_all.matchedWriters(), 1);

  for (int i = 1; i <= kRounds; ++i) {
    const auto seq = static_cast<std::uint64_t>(i);
    ASSERT_TRUE(a1.publish(frameOf("cam1", seq, kHere), "cam1", wallNs()));
    ASSERT_TRUE(b1.publish(frameOf("cam1", seq, kThere), "cam1", wallNs()));
    std::this_thread::sleep_for(20ms);
  }
  constexpr int kMost = kRounds * 9 / 10;
  waitUntil([&] { return a_all.total() >= kRounds && b_all.total() >= kRounds; }, 2s);
  EXPECT_GE(a_one.got("cam1", kHere), kMost);
  EXPECT_GE(a_all.got("cam1", kHere), kMost);
  EXPECT_GE(b_one.got("cam1", kThere), kMost);
  EXPECT_GE(b_all.got("cam1", kThere), kMost);
  EXPECT_EQ(a_one.got("cam1", kThere) + a_all.got("cam1", kThere), 0) << "A's readers got B's frames";
  EXPECT_EQ(b_one.got("cam1", kHere) + b_all.got("cam1", kHere), 0) << "B's readers got A's frames";
  // Only this test's frames (channel cam1, from A or B) count: other tests
  // running beside this one publish without a partition on the same domain
  // (WorkWithoutADeploymentPartition, on channels of their own), and a
  // reader of all channels in the default partition rightly gets theirs.
  EXPECT_EQ(d_all.got("cam1", kHere) + d_all.got("cam1", kThere), 0)
      << "a reader of all channels without a partition got a partitioned deployment's frames";
}

// Without a deployment partition, channels work the same way (partitions
// "frames/<channel>"). The channel is unique to this test, so other tests
// on the domain do not disturb it.
TEST_P(Channels, WorkWithoutADeploymentPartition) {
  auto pub_d = testing::openParticipant(GetParam().pub, "");
  auto sub_d = testing::openParticipant(GetParam().sub, "");
  const std::string mine = partition_, not_mine = partition_ + "-x";
  bus::Publisher<msg::Frame> w(*pub_d, bus::Topic::Frames, mine);
  bus::Publisher<msg::Frame> w_other(*pub_d, bus::Topic::Frames, not_mine);
  Counting one(*sub_d, bus::Channels::one(mine));
  Counting all(*sub_d, bus::Channels::all());
  ASSERT_TRUE(waitUntil([&] {
    return one.matchedWriters() >= 1 && w.matchedReaders() >= 2 && w_other.matchedReaders() >= 1;
  })) << "no discovery within 10 s";
  for (int i = 1; i <= kRounds; ++i) {
    ASSERT_TRUE(w.publish(frameOf("camA", static_cast<std::uint64_t>(i), kHere), "camA", wallNs()));
    ASSERT_TRUE(w_other.publish(frameOf("camB", static_cast<std::uint64_t>(i), kHere), "camB", wallNs()));
    std::this_thread::sleep_for(20ms);
  }
  constexpr int kMost = kRounds * 9 / 10;
  waitUntil([&] { return all.got("camA", kHere) >= kRounds && all.got("camB", kHere) >= kRounds; }, 2s);
  EXPECT_GE(one.got("camA", kHere), kMost);
  EXPECT_EQ(one.got("camB", kHere), 0);
  EXPECT_GE(all.got("camA", kHere), kMost);
  EXPECT_GE(all.got("camB", kHere), kMost);
}

INSTANTIATE_TEST_SUITE_P(AllVendorPairs, Channels, ::testing::ValuesIn(testing::kAllPairs), testing::pairName);

// Names: what becomes which DDS partition, and what is refused.
TEST(ChannelNames, MapToPartitionsUnderTheDeployment) {
  using V = std::vector<std::string>;
  EXPECT_EQ(bus::writerPartitions("site", bus::Topic::Frames, "cam1"), V{"site/frames/cam1"});
  EXPECT_EQ(bus::writerPartitions("", bus::Topic::Frames, "cam1"), V{"frames/cam1"});
  EXPECT_EQ(bus::writerPartitions("site", bus::Topic::Status, ""), V{"site"});
  EXPECT_EQ(bus::writerPartitions("", bus::Topic::Status, ""), V{});
  EXPECT_EQ(bus::readerPartitions("site", bus::Topic::Frames, bus::Channels()), V{"site"});
  EXPECT_EQ(bus::readerPartitions("site", bus::Topic::Frames, bus::Channels::of({"cam2", "cam1"})),
            (V{"site/frames/cam1", "site/frames/cam2"}));
  EXPECT_EQ(bus::readerPartitions("site", bus::Topic::Frames, bus::Channels::all()), (V{"site", "site/frames/*"}));
  EXPECT_EQ(bus::readerPartitions("", bus::Topic::Frames, bus::Channels::all()), (V{"", "frames/*"}));
}

TEST(ChannelNames, BadNamesAreRefusedWithAReason) {
  for (const std::string bad : {"", "a/b", "cam*", "cam?", "[ab]", "c\\d"})
    EXPECT_THROW(bus::Channels::one(bad), std::invalid_argument) << "'" << bad << "'";
  EXPECT_THROW(bus::Channels::of({}), std::invalid_argument);
  EXPECT_THROW(bus::writerPartitions("site", bus::Topic::Frames, "x/y"), std::invalid_argument);
  EXPECT_NE(bus::checkChannelName("cam*").find("wildcard"), std::string::npos) << bus::checkChannelName("cam*");
  EXPECT_EQ(bus::checkChannelName("cam_1-A.b"), "");
  EXPECT_EQ(bus::checkChannelName("", "partition"), "") << "no deployment partition is fine";
  for (const bus::Vendor v : {bus::Vendor::FastDds, bus::Vendor::CycloneDds}) {
    bus::ParticipantOptions o;
    o.vendor = v;
    o.domain_id = testing::testDomain();
    o.partition = "site*";  // would match every deployment whose name starts with "site"
    try {
      bus::Participant::open(o);
      ADD_FAILURE() << "a wildcard deployment partition was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("site*"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace panoptes
