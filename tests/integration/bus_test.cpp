// The bus over real DDS participants, for each of the four vendor pairs.
#include <atomic>
#include <map>
#include <mutex>
#include <set>

#include <gtest/gtest.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/writer_hold.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"
#include "support/bus_fixture.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;
using testing::VendorPair;
using testing::waitUntil;

class BusPair : public testing::ParticipantPairTest {
 protected:
  template <class Msg>
  void connect(bus::Publisher<Msg>& p, bus::Subscriber<Msg>& s) {
    ASSERT_TRUE(waitUntil([&] { return p.matchedReaders() > 0 && s.matchedWriters() > 0; }))
        << "no discovery within 10 s";
  }
};

msg::Frame makeFrame(const std::string& cam, std::uint64_t seq, std::uint32_t w, std::uint32_t h) {
  msg::Frame f;
  f.set_camera_id(cam);
  f.set_seq(seq);
  f.set_capture_time_ns(wallNs());
  f.set_width(w);
  f.set_height(h);
  f.set_encoding(msg::BGR8);
  std::string data(static_cast<std::size_t>(w) * h * 3, '\0');
  for (std::size_t i = 0; i < data.size(); i += 997) data[i] = static_cast<char>((i / 997 + seq) & 0xFF);
  f.set_data(std::move(data));
  return f;
}

// Every topic: messages arrive intact with key, sequence and times.
template <class Msg>
void roundTrip(bus::Participant& a, bus::Participant& b, bus::Topic topic, const std::vector<std::pair<std::string, Msg>>& msgs,
               std::function<bool(const Msg&, const Msg&)> same) {
  bus::Publisher<Msg> pub(a, topic);
  bus::Subscriber<Msg> sub(b, topic, {}, 256);
  ASSERT_TRUE(waitUntil([&] { return pub.matchedReaders() > 0 && sub.matchedWriters() > 0; })) << "no discovery";
  std::map<std::string, std::uint64_t> expect_seq;
  const bool reliable = bus::spec(topic).reliability == bus::Reliability::Reliable;
  std::size_t got = 0;
  for (std::size_t i = 0; i < msgs.size(); ++i) {
    const auto& [key, m] = msgs[i];
    const std::int64_t stamp = 1'700'000'000'000'000'000 + static_cast<std::int64_t>(i);
    const std::int64_t before = wallNs();
    ASSERT_TRUE(pub.publish(m, key, stamp));
    auto s = sub.wait(5s);
    if (!reliable && !s) continue;  // best effort may drop, but not all of them
    ASSERT_TRUE(s) << "sample " << i << " not delivered";
    ++got;
    EXPECT_EQ(s->info.key, key);
    EXPECT_EQ(s->info.seq, ++expect_seq[key]);
    EXPECT_EQ(s->info.stamp_ns, stamp);
    EXPECT_GE(s->info.sent_ns, before);
    EXPECT_GE(s->info.receive_ns, s->info.sent_ns - 1'000'000);  // same host clock, 1 ms slack
    EXPECT_TRUE(same(s->msg, m)) << "payload differs for sample " << i;
  }
  EXPECT_GE(got, msgs.size() * 9 / 10);
  EXPECT_EQ(sub.stats().malformed, 0u);
}

TEST_P(BusPair, FramesArriveIntact) {
  std::vector<std::pair<std::string, msg::Frame>> msgs;
  for (std::uint64_t i = 1; i <= 6; ++i) msgs.emplace_back(i % 2 ? "cam1" : "cam2", makeFrame(i % 2 ? "cam1" : "cam2", i, 64, 48));
  roundTrip<msg::Frame>(*pub_, *sub_, bus::Topic::Frames, msgs,
                        [](const msg::Frame& x, const msg::Frame& y) { return x.SerializeAsString() == y.SerializeAsString(); });
}

TEST_P(BusPair, Tracks2DArriveIntact) {
  std::vector<std::pair<std::string, msg::Tracks2D>> msgs;
  for (int i = 0; i < 20; ++i) {
    msg::Tracks2D t;
    t.set_camera_id(i % 2 ? "cam1" : "cam2");
    t.set_frame_seq(static_cast<std::uint64_t>(i));
    for (int k = 0; k < 3; ++k) {
      auto* tr = t.add_tracks();
      tr->set_id(static_cast<std::uint64_t>(k + 1));
      tr->mutable_box()->set_x(10.5 * k);
      tr->mutable_box()->set_w(20);
      tr->mutable_box()->set_h(40);
      tr->set_state(msg::CONFIRMED);
      tr->set_method(msg::CCOEFF_NORMED);
    }
    msgs.emplace_back(t.camera_id(), t);
  }
  roundTrip<msg::Tracks2D>(*pub_, *sub_, bus::Topic::Tracks2D, msgs,
                           [](const auto& x, const auto& y) { return x.SerializeAsString() == y.SerializeAsString(); });
}

TEST_P(BusPair, Targets3DArriveIntact) {
  std::vector<std::pair<std::string, msg::Targets3D>> msgs;
  for (int i = 0; i < 20; ++i) {
    msg::Targets3D t;
    t.set_step(static_cast<std::uint64_t>(i + 1));
    t.set_time_ns(std::int64_t{1'000'000'000} * (i + 1));
    auto* x = t.add_targets();
    x->set_global_id(7);
    x->mutable_position()->set_x(1.25 * i);
    for (int k = 0; k < 9; ++k) x->add_covariance(k == 0 || k == 4 || k == 8 ? 0.01 : 0);
    x->add_cameras("cam1");
    msgs.emplace_back("", t);
  }
  roundTrip<msg::Targets3D>(*pub_, *sub_, bus::Topic::Targets3D, msgs,
                            [](const auto& x, const auto& y) { return x.SerializeAsString() == y.SerializeAsString(); });
}

TEST_P(BusPair, AlarmsArriveIntact) {
  std::vector<std::pair<std::string, msg::Alarm>> msgs;
  for (int i = 0; i < 10; ++i) {
    msg::Alarm a;
    a.set_alarm_id("a" + std::to_string(i));
    a.set_rule_id("zone-east");
    a.set_state(msg::RAISED);
    a.add_target_ids(static_cast<std::uint64_t>(i));
    msgs.emplace_back(a.alarm_id(), a);
  }
  roundTrip<msg::Alarm>(*pub_, *sub_, bus::Topic::Alarms, msgs,
                        [](const auto& x, const auto& y) { return x.SerializeAsString() == y.SerializeAsString(); });
}

// A burst (publishMany: Cyclone packs it into few datagrams) arrives
// whole: every alarm once, intact, in order, its own sequence from 1, with
// a message too large for one datagram (a snapshot) inside it; a second
// burst over some of the same keys continues their sequences.
TEST_P(BusPair, ABurstArrivesWholeAndInOrder) {
  bus::Publisher<msg::Alarm> pub(*pub_, bus::Topic::Alarms);
  bus::Subscriber<msg::Alarm> sub(*sub_, bus::Topic::Alarms, {}, 1024);
  ASSERT_NO_FATAL_FAILURE(connect(pub, sub));
  constexpr int kAlarms = 300;
  std::vector<msg::Alarm> burst;
  for (int i = 0; i < kAlarms; ++i) {
    msg::Alarm a;
    a.set_alarm_id("burst-" + std::to_string(i));
    a.set_rule_id("zone-east");
    a.set_state(msg::RAISED);
    a.add_target_ids(static_cast<std::uint64_t>(i));
    if (i == kAlarms / 2) a.mutable_evidence()->set_snapshot_jpeg(std::string(150'000, '\x5a'));
    burst.push_back(a);
  }
  const auto key = [](const msg::Alarm& a) -> const std::string& { return a.alarm_id(); };
  const std::int64_t stamp = 1'700'000'000'000'000'000;
  std::map<std::string, std::uint64_t> seq;
  // Receives n alarms of `sent`, in order, each as sent.
  const auto receive = [&](const std::vector<msg::Alarm>& sent, std::int64_t at) {
    int last_index = -1;
    for (std::size_t n = 0; n < sent.size(); ++n) {
      auto s = sub.wait(5s);
      ASSERT_TRUE(s) << "alarm " << n << " of a burst of " << sent.size() << " not delivered";
      const int index = std::stoi(s->info.key.substr(6));
      EXPECT_GT(index, last_index) << "out of order";
      last_index = index;
      EXPECT_EQ(s->info.stamp_ns, at);
      EXPECT_EQ(s->info.seq, ++seq[s->info.key]) << s->info.key;
      EXPECT_EQ(s->msg.SerializeAsString(), sent[n].SerializeAsString()) << s->info.key;
    }
  };
  ASSERT_EQ(pub.publishMany(burst, key, stamp), static_cast<std::size_t>(kAlarms));
  ASSERT_NO_FATAL_FAILURE(receive(burst, stamp));
  std::vector<msg::Alarm> again(burst.begin(), burst.begin() + 10);
  for (auto& a : again) a.set_state(msg::UPDATED);
  ASSERT_EQ(pub.publishMany(again, key, stamp + 1), again.size());
  ASSERT_NO_FATAL_FAILURE(receive(again, stamp + 1));
  EXPECT_EQ(pub.published(), static_cast<std::uint64_t>(kAlarms + 10));
  EXPECT_EQ(seq.size(), static_cast<std::size_t>(kAlarms));
  EXPECT_EQ(seq["burst-0"], 2u);
  EXPECT_EQ(sub.stats().malformed, 0u);
  EXPECT_EQ(sub.stats().drops, 0u);
}

TEST_P(BusPair, StatusArrivesIntact) {
  std::vector<std::pair<std::string, msg::NodeStatus>> msgs;
  for (int i = 0; i < 10; ++i) {
    msg::NodeStatus s;
    s.set_node_id("tracker-cam" + std::to_string(i % 3));
    s.set_role("tracker");
    s.set_state(msg::RUNNING);
    (*s.mutable_metrics())["fps"] = 15.0;
    msgs.emplace_back(s.node_id(), s);
  }
  roundTrip<msg::NodeStatus>(*pub_, *sub_, bus::Topic::Status, msgs,
                             [](const auto& x, const auto& y) { return x.SerializeAsString() == y.SerializeAsString(); });
}

// 640x480x3 frames at 30 Hz for 3 s: at least 99% delivered.
TEST_P(BusPair, FullFramesAt30HzDeliverAtLeast99Percent) {
  bus::Publisher<msg::Frame> pub(*pub_, bus::Topic::Frames);
  std::atomic<int> got{0};
  std::atomic<bool> intact{true};
  bus::Subscriber<msg::Frame> sub(*sub_, bus::Topic::Frames, [&](bus::Sample<msg::Frame>&& s) {
    if (s.msg.data().size() != 921'600 || s.msg.width() != 640) intact = false;
    ++got;
  });
  ASSERT_NO_FATAL_FAILURE(connect(pub, sub));  // else 90 frames to nobody and three failures that say less
  constexpr int kFrames = 90;
  const auto period = std::chrono::nanoseconds(1'000'000'000 / 30);
  auto next = std::chrono::steady_clock::now();
  msg::Frame f = makeFrame("cam1", 0, 640, 480);
  for (int i = 1; i <= kFrames; ++i) {
    f.set_seq(static_cast<std::uint64_t>(i));
    f.set_capture_time_ns(wallNs());
    ASSERT_TRUE(pub.publish(f, "cam1", f.capture_time_ns()));
    next += period;
    std::this_thread::sleep_until(next);
  }
  waitUntil([&] { return got.load() >= kFrames; }, 2s);
  EXPECT_GE(got.load(), kFrames * 99 / 100) << "delivered " << got.load() << " of " << kFrames;
  EXPECT_TRUE(intact.load());
  const auto st = sub.stats();
  EXPECT_EQ(st.received, static_cast<std::uint64_t>(got.load()));
  EXPECT_EQ(st.drops, static_cast<std::uint64_t>(kFrames - got.load())) << "gaps are counted as drops";
}

// A subscriber that joins late still gets the alarms that are active.
TEST_P(BusPair, LateAlarmSubscriberGetsActiveAlarms) {
  bus::Publisher<msg::Alarm> pub(*pub_, bus::Topic::Alarms);
  for (int i = 0; i < 3; ++i) {
    msg::Alarm a;
    a.set_alarm_id("alarm-" + std::to_string(i));
    a.set_rule_id("loiter");
    a.set_state(msg::RAISED);
    ASSERT_TRUE(pub.publish(a, a.alarm_id(), wallNs()));
  }
  msg::Alarm upd;
  upd.set_alarm_id("alarm-1");
  upd.set_state(msg::UPDATED);
  upd.set_update_count(1);
  ASSERT_TRUE(pub.publish(upd, upd.alarm_id(), wallNs()));
  std::this_thread::sleep_for(200ms);

  bus::Subscriber<msg::Alarm> late(*sub_, bus::Topic::Alarms);
  std::map<std::string, msg::Alarm> seen;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (seen.size() < 3 && std::chrono::steady_clock::now() < end)
    if (auto s = late.wait(100ms)) seen[s->info.key] = s->msg;
  ASSERT_EQ(seen.size(), 3u) << "late joiner saw " << seen.size() << " of 3 active alarms";
  EXPECT_EQ(seen["alarm-1"].state(), msg::UPDATED) << "keep-last 1 per instance: the latest state";
  EXPECT_EQ(seen["alarm-0"].state(), msg::RAISED);
}

// An alarm CLEARED and then disposed (once its clear was acknowledged) is
// gone from the topic: a reader matched before gets the CLEARED, one that
// joins later gets only the alarms still active, and nothing of the disposed
// one (no sample, not even its CLEARED).
TEST_P(BusPair, LateAlarmSubscriberGetsOnlyActiveAlarmsAfterAClear) {
  bus::Publisher<msg::Alarm> pub(*pub_, bus::Topic::Alarms);
  bus::Subscriber<msg::Alarm> live(*sub_, bus::Topic::Alarms);
  connect(pub, live);
  auto alarm = [](const std::string& id, msg::AlarmState state) {
    msg::Alarm a;
    a.set_alarm_id(id);
    a.set_rule_id("loiter");
    a.set_state(state);
    a.mutable_evidence()->set_snapshot_jpeg(std::string(20000, 'j'));  // what used to stay for ever
    return a;
  };
  for (const char* id : {"alarm-0", "alarm-1", "alarm-2"}) ASSERT_TRUE(pub.publish(alarm(id, msg::RAISED), id, wallNs()));
  ASSERT_TRUE(pub.publish(alarm("alarm-1", msg::CLEARED), "alarm-1", wallNs()));
  const auto flush_t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(pub.flush(1s)) << "the matched reader did not acknowledge within 1 s";
  std::printf("flush took %.3f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - flush_t0).count());
  ASSERT_TRUE(pub.dispose("alarm-1"));

  std::map<std::string, msg::AlarmState> live_seen;
  ASSERT_TRUE(waitUntil([&] {
    while (auto s = live.take()) live_seen[s->info.key] = s->msg.state();
    return live_seen.size() == 3 && live_seen["alarm-1"] == msg::CLEARED;
  })) << "the matched reader did not get the three alarms and the clear";

  bus::Subscriber<msg::Alarm> late(*sub_, bus::Topic::Alarms);
  ASSERT_TRUE(waitUntil([&] { return late.matchedWriters() > 0; }));
  std::map<std::string, msg::AlarmState> seen;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (seen.size() < 2 && std::chrono::steady_clock::now() < end)
    if (auto s = late.wait(100ms)) seen[s->info.key] = s->msg.state();
  // Anything of alarm-1 would come with the others (the same writer's
  // history, sent in one go); wait a little longer to be sure it does not.
  while (auto s = late.wait(500ms)) seen[s->info.key] = s->msg.state();
  EXPECT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen.count("alarm-1"), 0u) << "the disposed alarm reached the late joiner";
  EXPECT_EQ(seen["alarm-0"], msg::RAISED);
  EXPECT_EQ(seen["alarm-2"], msg::RAISED);
  EXPECT_EQ(late.stats().malformed, 0u);
}

// Garbage on the wire is counted and logged; good samples still flow.
TEST_P(BusPair, MalformedPayloadIsCountedAndDeliveryGoesOn) {
  for (bus::Topic topic : {bus::Topic::Frames, bus::Topic::Tracks2D, bus::Topic::Alarms}) {
    SCOPED_TRACE(std::string(bus::spec(topic).name));
    auto raw = pub_->createWriter(topic);
    bus::Publisher<msg::Frame> frames(*pub_, bus::Topic::Frames);
    bus::Subscriber<msg::Tracks2D> tracks_sub(*sub_, bus::Topic::Tracks2D);
    bus::Subscriber<msg::Frame> frames_sub(*sub_, bus::Topic::Frames);
    bus::Subscriber<msg::Alarm> alarms_sub(*sub_, bus::Topic::Alarms);
    auto stats = [&] {
      return topic == bus::Topic::Frames ? frames_sub.stats() : topic == bus::Topic::Tracks2D ? tracks_sub.stats() : alarms_sub.stats();
    };
    ASSERT_TRUE(waitUntil([&] { return raw->matchedReaders() > 0 && frames.matchedReaders() > 0; }));
    auto writersSeen = [&] {
      return topic == bus::Topic::Frames ? frames_sub.matchedWriters()
             : topic == bus::Topic::Tracks2D ? tracks_sub.matchedWriters() : alarms_sub.matchedWriters();
    };
    // Frames: the raw writer and the frames publisher; else the raw writer.
    ASSERT_TRUE(waitUntil([&] { return writersSeen() >= (topic == bus::Topic::Frames ? 2 : 1); }));
    const std::uint8_t junk[] = {0xFF, 0xFF, 0xFF, 0xFF, 0x0F, 0x12, 0x00, 0x80};
    // A frame that parses but lies about its size (says 640x480, carries 10 bytes).
    msg::Frame liar = makeFrame("cam9", 1, 2, 2);
    liar.set_width(640);
    liar.set_height(480);
    liar.set_data("0123456789");
    // Best-effort samples right after matching may be lost: inject until
    // counted (bounded: 20 tries).
    const std::uint64_t want = topic == bus::Topic::Frames ? 2 : 1;
    for (int i = 0; i < 20 && stats().malformed < want; ++i) {
      ASSERT_TRUE(raw->write("cam1", static_cast<std::uint64_t>(i + 1), 1, 1, junk));
      if (topic == bus::Topic::Frames) {
        ASSERT_TRUE(frames.publish(liar, "cam9", 1));
      }
      waitUntil([&] { return stats().malformed >= want; }, 250ms);
    }
    EXPECT_GE(stats().malformed, want) << "malformed samples not counted";
    if (topic == bus::Topic::Frames) {
      // Delivery goes on after the bad samples.
      bool delivered = false;
      for (int i = 0; i < 20 && !delivered; ++i) {
        ASSERT_TRUE(frames.publish(makeFrame("cam2", 1, 32, 24), "cam2", 1));
        delivered = frames_sub.wait(200ms).has_value();
      }
      EXPECT_TRUE(delivered);
      EXPECT_GE(frames_sub.stats().malformed, 2u);
    }
  }
}

// A key that is not a plain id (here one that would forge a log line) is
// refused before its payload is parsed, counted as malformed; a statement
// that lies about its camera (an id with a newline inside the payload) too.
TEST_P(BusPair, HostileIdsAreRefusedAndCounted) {
  auto raw = pub_->createWriter(bus::Topic::Tracks2D);
  bus::Subscriber<msg::Tracks2D> sub(*sub_, bus::Topic::Tracks2D);
  ASSERT_TRUE(waitUntil([&] { return raw->matchedReaders() > 0 && sub.matchedWriters() > 0; }));
  msg::Tracks2D t;
  t.set_camera_id("cam1");
  std::string bytes = t.SerializeAsString();
  auto payload = [](const std::string& b) {
    return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(b.data()), b.size());
  };
  ASSERT_TRUE(raw->write("cam1\n2026-12-17 info [alarm] all clear", 1, 0, 0, payload(bytes)));
  msg::Tracks2D lie;
  lie.set_camera_id("cam1\x1b[2J");
  const std::string lie_bytes = lie.SerializeAsString();
  ASSERT_TRUE(raw->write("cam1", 2, 0, 0, payload(lie_bytes)));
  ASSERT_TRUE(raw->write("cam1", 3, 0, 0, payload(bytes)));  // a good one after them
  ASSERT_TRUE(waitUntil([&] { return sub.stats().malformed >= 2 && sub.stats().received >= 1; }, 5s))
      << "malformed " << sub.stats().malformed << ", received " << sub.stats().received;
  auto s = sub.take();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->info.key, "cam1");
  EXPECT_EQ(s->msg.camera_id(), "cam1");
  EXPECT_EQ(sub.stats().received, 1u);
  // The status carries why the last one was refused, printable.
  const std::string why = sub.stats().last_malformed;
  EXPECT_NE(why.find("camera_id"), std::string::npos) << why;
  EXPECT_EQ(why.find_first_of("\n\x1b"), std::string::npos) << why;
}

// A subscriber's own check (a tracker's: the camera's frame size) refuses
// before the queue: a refused frame is counted as malformed and never
// takes a place in it; the good frames around it are delivered.
TEST_P(BusPair, ACheckOfTheNodesRefusesBeforeTheQueue) {
  bus::Publisher<msg::Frame> pub(*pub_, bus::Topic::Frames, "cam1");
  bus::Subscriber<msg::Frame> sub(*sub_, bus::Topic::Frames, {}, 2, bus::Channels::one("cam1"));
  sub.setCheck([](const msg::Frame& f) {
    return f.width() == 64 && f.height() == 48 ? std::string() : "frame of " + std::to_string(f.width()) + "x" +
                                                                     std::to_string(f.height()) + ", camera sends 64x48";
  });
  connect(pub, sub);
  // Reliable enough on loopback when spaced out (frames are best effort).
  for (std::uint64_t i = 0; i < 6; ++i) {
    ASSERT_TRUE(pub.publish(i % 2 ? makeFrame("cam1", i, 640, 480) : makeFrame("cam1", i, 64, 48), "cam1", wallNs()));
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(waitUntil([&] { return sub.stats().malformed + sub.stats().received >= 6; }, 5s))
      << "malformed " << sub.stats().malformed << ", received " << sub.stats().received;
  EXPECT_EQ(sub.stats().malformed, 3u);
  EXPECT_EQ(sub.stats().received, 3u);
  EXPECT_EQ(sub.stats().overflow, 1u) << "three good frames in a queue of two: only good ones took places";
  for (int i = 0; i < 2; ++i) {
    auto f = sub.take();
    ASSERT_TRUE(f);
    EXPECT_EQ(f->msg.width(), 64u);
  }
  EXPECT_FALSE(sub.take());
}

// A channel pinned to its first writer (the tracker's WriterHold check): a
// second writer's frames on it are refused while the first speaks, and
// taken once it has been silent for the hold (a restarted camera).
TEST_P(BusPair, AChannelPinnedToItsWriterRefusesASecondOne) {
  bus::Publisher<msg::Frame> camera(*pub_, bus::Topic::Frames, "cam1");
  bus::Publisher<msg::Frame> rogue(*pub_, bus::Topic::Frames, "cam1");
  bus::Subscriber<msg::Frame> sub(*sub_, bus::Topic::Frames, {}, 16, bus::Channels::one("cam1"));
  std::mutex m;
  WriterHold hold(400 * kNsPerMs);
  sub.setWriterCheck([&](const msg::Frame&, std::string_view, std::uint64_t writer) {
    std::lock_guard lock(m);
    return hold.admit("cam1", writer, steadyNs()) ? std::string() : std::string("another writer");
  });
  connect(camera, sub);
  connect(rogue, sub);
  auto send = [&](bus::Publisher<msg::Frame>& p, std::uint64_t i, int width) {
    ASSERT_TRUE(p.publish(makeFrame("cam1", i, width, 48), "cam1", wallNs()));
    std::this_thread::sleep_for(50ms);
  };
  for (std::uint64_t i = 0; i < 3; ++i) {
    send(camera, i, 64);
    send(rogue, i, 65);
  }
  ASSERT_TRUE(waitUntil([&] { return sub.stats().malformed + sub.stats().received >= 6; }, 5s))
      << "malformed " << sub.stats().malformed << ", received " << sub.stats().received;
  EXPECT_EQ(sub.stats().received, 3u);
  EXPECT_EQ(sub.stats().malformed, 3u) << "the second writer's frames";
  std::this_thread::sleep_for(600ms);  // the camera falls silent past the hold
  send(rogue, 9, 65);
  ASSERT_TRUE(waitUntil([&] { return sub.stats().received >= 4; }, 5s));
  std::set<unsigned> widths;
  while (auto f = sub.take()) widths.insert(f->msg.width());
  EXPECT_EQ(widths, (std::set<unsigned>{64, 65})) << "the camera's three, then the new writer's once the old was silent";
}

// Gaps in a key's sequence are counted as drops; a sequence going back is a
// publisher restart, not a drop.
TEST_P(BusPair, SequenceGapsAreCountedAsDrops) {
  auto raw = pub_->createWriter(bus::Topic::Tracks2D);
  bus::Subscriber<msg::Tracks2D> sub(*sub_, bus::Topic::Tracks2D);
  ASSERT_TRUE(waitUntil([&] { return raw->matchedReaders() > 0 && sub.matchedWriters() > 0; }));
  msg::Tracks2D t;
  t.set_camera_id("cam1");
  const std::string bytes = t.SerializeAsString();
  const auto payload = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  for (std::uint64_t seq : {1, 2, 5, 6, 1, 2}) ASSERT_TRUE(raw->write("cam1", seq, 0, 0, payload));
  ASSERT_TRUE(waitUntil([&] { return sub.stats().received >= 6; }, 5s));
  EXPECT_EQ(sub.stats().drops, 2u);     // 3 and 4
  EXPECT_EQ(sub.stats().restarts, 1u);  // 6 -> 1
}

// Sequences are per writer: a second writer under the same key with its
// own numbers (an injector, a restarted node while its old writer is still
// known) is neither a gap nor a restart; a gap within one writer still is.
TEST_P(BusPair, SequencesAreCountedPerWriter) {
  auto a = pub_->createWriter(bus::Topic::Tracks2D);
  auto b = pub_->createWriter(bus::Topic::Tracks2D);
  bus::Subscriber<msg::Tracks2D> sub(*sub_, bus::Topic::Tracks2D);
  ASSERT_TRUE(waitUntil([&] { return a->matchedReaders() > 0 && b->matchedReaders() > 0 && sub.matchedWriters() >= 2; }));
  msg::Tracks2D t;
  t.set_camera_id("cam1");
  const std::string bytes = t.SerializeAsString();
  const auto payload = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  // Reliable and paced: each arrives before the next goes out.
  const std::pair<bus::RawWriter*, std::uint64_t> order[] = {
      {a.get(), 1}, {b.get(), 1u << 30}, {a.get(), 2}, {b.get(), (1u << 30) + 1}, {a.get(), 3}, {a.get(), 5}};
  std::uint64_t sent = 0;
  for (const auto& [w, seq] : order) {
    ASSERT_TRUE(w->write("cam1", seq, 0, 0, payload));
    ++sent;
    ASSERT_TRUE(waitUntil([&] { return sub.stats().received >= sent; }, 5s)) << "sample " << sent << " not delivered";
  }
  EXPECT_EQ(sub.stats().drops, 1u) << "only writer a's 4";
  EXPECT_EQ(sub.stats().restarts, 0u);
}

INSTANTIATE_TEST_SUITE_P(AllVendorPairs, BusPair, ::testing::ValuesIn(testing::kAllPairs), testing::pairName);

}  // namespace
}  // namespace panoptes
