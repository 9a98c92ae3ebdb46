// End to end, with faults: the ten node processes of the standard pipeline
// (e2e_support.hpp) on the standard synthetic scenario, and what must hold
// while and after something goes wrong.
//
// Run 1 (CorruptedMessagesThenTrackerRestart), one scenario window of 32 s:
//   - at 4 s, a burst of corrupted messages on every topic from a test
//     participant, with the keys of real publishers: garbage bytes,
//     truncated protobuf, length prefixes that lie, payloads whose sizes lie,
//     a payload under the wrong camera's key. Every node keeps running,
//     counts each one (NodeStatus topic counters, `malformed`), and the
//     pipeline output goes on;
//   - at 12 s, tracker-cam2 is SIGKILLed, and started again 2.5 s later:
//     fusion steps on with the other cameras, keeps the targets they see,
//     and takes cam2 back within 2 s of the new tracker's first Tracks2D;
//   - over the whole window every expected event raises its alarm once.
// Run 2 (CameraStops), 24 s: camera-cam3 is SIGKILLed at 10 s: a camera
//   health alarm for cam3 (and for no other camera), fusion DEGRADED naming
//   cam3, the targets the other cameras see kept.
// AlarmNodeRefusesATargets3DFromTheFuture, 7 s, alarm_node alone: one
//   Targets3D an hour ahead must not raise camera-health alarms nor a
//   second zone alarm for the same target.
#include <random>

#include <gtest/gtest.h>

#include "e2e/e2e_support.hpp"
#include "panoptes/frame.pb.h"

namespace panoptes {
namespace {

using namespace std::chrono_literals;
using e2e::Observed;

// ------------------------------------------------------------ corrupted payloads

using Bytes = std::vector<std::uint8_t>;

Bytes serialize(const google::protobuf::MessageLite& m) {
  Bytes b(m.ByteSizeLong());
  m.SerializeToArray(b.data(), static_cast<int>(b.size()));
  return b;
}

// Bytes that are not a protobuf message: the first byte is a tag with wire
// type 7, which does not exist.
Bytes garbage(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  Bytes b(n);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng());
  b[0] = 0xFF;
  return b;
}

// A real message cut short inside a field (the last byte of a
// length-delimited field is missing, so its length lies).
template <class Msg>
Bytes truncated(const Msg& m, double fraction) {
  Bytes b = serialize(m);
  std::size_t n = static_cast<std::size_t>(static_cast<double>(b.size()) * fraction);
  Msg probe;
  while (n > 1 && probe.ParseFromArray(b.data(), static_cast<int>(n))) --n;  // a cut that leaves a valid message is not one
  b.resize(n);
  return b;
}

// A real message followed by a bytes field whose length prefix claims 2 GB.
template <class Msg>
Bytes lyingLength(const Msg& m) {
  Bytes b = serialize(m);
  // field 15, wire type 2 (length-delimited); varint 0x7FFFFFF0
  for (std::uint8_t x : {0x7A, 0xF0, 0xFF, 0xFF, 0xFF, 0x07}) b.push_back(x);
  return b;
}

struct Injection {
  bus::Topic topic;
  std::string key;
  std::string what;
  Bytes payload;
};

// What a subscriber of this message type does with `payload` under `key`
// (bus::decodePayload): -1 when it refuses it (parse or checks), else how
// many bad elements it drops from it (0: taken whole).
template <class Msg>
int verdict(const std::string& key, const Bytes& payload) {
  bus::RawSample raw;
  raw.key = key;
  raw.payload = std::span<const std::uint8_t>(payload.data(), payload.size());
  Msg m;
  bus::Dropped dropped;
  if (!bus::decodePayload(raw, &m, &dropped).empty()) return -1;
  return dropped.count;
}

msg::Frame realFrame(const std::string& camera, Nanos capture_ns) {
  msg::Frame f;
  f.set_camera_id(camera);
  f.set_seq(1);
  f.set_capture_time_ns(capture_ns);
  f.set_width(640);
  f.set_height(480);
  f.set_encoding(msg::BGR8);
  f.set_data(std::string(640 * 480 * 3, '\x40'));
  return f;
}

msg::Tracks2D realTracks(const std::string& camera, Nanos capture_ns) {
  msg::Tracks2D t;
  t.set_camera_id(camera);
  t.set_frame_seq(1);
  t.set_capture_time_ns(capture_ns);
  t.set_width(640);
  t.set_height(480);
  for (int i = 0; i < 3; ++i) {
    auto* x = t.add_tracks();
    x->set_id(900 + static_cast<std::uint64_t>(i));
    x->mutable_box()->set_x(100 + 150 * i);
    x->mutable_box()->set_y(200);
    x->mutable_box()->set_w(40);
    x->mutable_box()->set_h(100);
    x->mutable_foot()->set_x(120 + 150 * i);
    x->mutable_foot()->set_y(300);
    x->set_score(0.9);
    x->set_state(msg::CONFIRMED);
  }
  return t;
}

msg::Targets3D realTargets(Nanos t) {
  msg::Targets3D m;
  m.set_time_ns(t);
  m.set_step(1);
  auto* x = m.add_targets();
  x->set_global_id(999);
  x->mutable_position()->set_x(5);
  x->mutable_position()->set_y(5);
  for (int i = 0; i < 9; ++i) x->add_covariance(i % 4 == 0 ? 0.01 : 0);
  x->add_cameras("cam1");
  x->set_state(msg::TARGET_CONFIRMED);
  return m;
}

msg::Alarm realAlarm(Nanos t) {
  msg::Alarm a;
  a.set_alarm_id("r_gate-999-1");
  a.set_rule_id("r_gate");
  a.set_rule_kind("tripwire");
  a.set_state(msg::RAISED);
  a.mutable_where()->set_x(8);
  a.mutable_where()->set_y(2);
  a.set_time_ns(t);
  a.set_message("injected");
  return a;
}

msg::NodeStatus realStatus(Nanos t) {
  msg::NodeStatus s;
  s.set_node_id("camera-cam1");
  s.set_role("camera");
  s.set_camera_id("cam1");
  s.set_state(msg::RUNNING);
  s.set_time_ns(t);
  return s;
}

// Per topic, each kind of corruption, under a real publisher's key.
std::vector<Injection> corruptions(Nanos now) {
  std::vector<Injection> v;
  auto add = [&](bus::Topic t, const std::string& key, const std::string& what, Bytes b) {
    v.push_back({t, key, what, std::move(b)});
  };
  std::uint32_t seed = 7;
  for (const bus::Topic t : {bus::Topic::Frames, bus::Topic::Tracks2D, bus::Topic::Targets3D, bus::Topic::Alarms,
                             bus::Topic::Status}) {
    const std::string key = t == bus::Topic::Frames || t == bus::Topic::Tracks2D ? "cam1"
                            : t == bus::Topic::Alarms                            ? "r_gate-999-1"
                            : t == bus::Topic::Status                            ? "camera-cam1"
                                                                                 : "";
    add(t, key, "garbage (64 bytes)", garbage(64, seed++));
    add(t, key, "garbage (4000 bytes)", garbage(4000, seed++));
    // An empty Targets3D parses (proto3, no required fields) and passes the
    // bus's checks: it is not corrupted but a step at time 0 (see the report).
    if (t != bus::Topic::Targets3D) add(t, key, "empty payload", {});
    switch (t) {
      case bus::Topic::Frames: {
        const auto f = realFrame("cam1", now);
        add(t, key, "truncated frame", truncated(f, 0.5));
        add(t, key, "frame with a lying length prefix", lyingLength(f));
        msg::Frame lie = f;
        lie.set_data(std::string(1000, '\x40'));
        add(t, key, "640x480 BGR8 frame carrying 1000 bytes", serialize(lie));
        lie = f;
        lie.set_width(100000);
        add(t, key, "frame 100000 pixels wide", serialize(lie));
        lie = f;
        lie.set_encoding(msg::JPEG);
        lie.set_data("not a jpeg");
        add(t, key, "JPEG frame without a JPEG marker", serialize(lie));
        lie = f;
        lie.clear_camera_id();
        add(t, key, "frame without camera id", serialize(lie));
        break;
      }
      case bus::Topic::Tracks2D: {
        const auto m = realTracks("cam1", now);
        add(t, key, "truncated tracks", truncated(m, 0.7));
        add(t, key, "tracks with a lying length prefix", lyingLength(m));
        msg::Tracks2D lie = m;
        lie.mutable_tracks(1)->mutable_box()->set_w(-50);
        add(t, key, "track with a negative box width", serialize(lie));
        lie = m;
        lie.mutable_tracks(0)->set_score(std::nan(""));
        add(t, key, "track with a NaN score", serialize(lie));
        lie = m;
        lie.clear_camera_id();
        add(t, key, "tracks without camera id", serialize(lie));
        break;
      }
      case bus::Topic::Targets3D: {
        const auto m = realTargets(now);
        add(t, key, "truncated targets", truncated(m, 0.8));
        add(t, key, "targets with a lying length prefix", lyingLength(m));
        msg::Targets3D lie = m;
        lie.mutable_targets(0)->mutable_position()->set_x(std::nan(""));
        add(t, key, "target at NaN", serialize(lie));
        lie = m;
        lie.mutable_targets(0)->clear_covariance();
        for (int i = 0; i < 5; ++i) lie.mutable_targets(0)->add_covariance(1);
        add(t, key, "target with 5 covariance values", serialize(lie));
        break;
      }
      case bus::Topic::Alarms: {
        const auto m = realAlarm(now);
        add(t, key, "truncated alarm", truncated(m, 0.6));
        add(t, key, "alarm with a lying length prefix", lyingLength(m));
        msg::Alarm lie = m;
        lie.clear_alarm_id();
        add(t, key, "alarm without id", serialize(lie));
        lie = m;
        lie.mutable_where()->set_y(std::numeric_limits<double>::infinity());
        add(t, key, "alarm at infinity", serialize(lie));
        break;
      }
      case bus::Topic::Status: {
        const auto m = realStatus(now);
        add(t, key, "truncated status", truncated(m, 0.5));
        add(t, key, "status with a lying length prefix", lyingLength(m));
        msg::NodeStatus lie = m;
        lie.clear_node_id();
        add(t, key, "status without node id", serialize(lie));
        break;
      }
      case bus::Topic::AlarmAcks: break;  // written by consoles, which this test does not run
    }
  }
  return v;
}

int verdictOf(const Injection& i) {
  switch (i.topic) {
    case bus::Topic::Frames: return verdict<msg::Frame>(i.key, i.payload);
    case bus::Topic::Tracks2D: return verdict<msg::Tracks2D>(i.key, i.payload);
    case bus::Topic::Targets3D: return verdict<msg::Targets3D>(i.key, i.payload);
    case bus::Topic::Alarms: return verdict<msg::Alarm>(i.key, i.payload);
    case bus::Topic::Status: return verdict<msg::NodeStatus>(i.key, i.payload);
    case bus::Topic::AlarmAcks: return verdict<msg::AlarmAck>(i.key, i.payload);
  }
  return -1;
}

// Messages that parse and pass the bus's checks but lie: under the wrong
// camera's key (a camera's frames and tracks are keyed by its id), frames
// of another size or encoding than the camera's, or captured an hour from
// now (fusion's steps only go forward: one such step
// would stall it). The nodes must refuse them too.
std::vector<Injection> lies(Nanos now) {
  const Nanos hour = 3600 * kNsPerSecond;
  std::vector<Injection> v;
  v.push_back({bus::Topic::Frames, "cam1", "cam3's frame under key cam1", serialize(realFrame("cam3", now))});
  v.push_back({bus::Topic::Frames, "cam1", "cam1's frame from an hour ahead", serialize(realFrame("cam1", now + hour))});
  // Not what cam1 sends (640x480 BGR8, the size its calibration is for):
  // refused before the tracker's queue.
  msg::Frame big = realFrame("cam1", now);
  big.set_width(1280);
  big.set_height(720);
  big.set_data(std::string(1280 * 720 * 3, '\x40'));
  v.push_back({bus::Topic::Frames, "cam1", "a 1280x720 frame as cam1's", serialize(big)});
  msg::Frame gray = realFrame("cam1", now);
  gray.set_encoding(msg::GRAY8);
  gray.set_data(std::string(640 * 480, '\x40'));
  v.push_back({bus::Topic::Frames, "cam1", "a GRAY8 frame as cam1's", serialize(gray)});
  v.push_back({bus::Topic::Tracks2D, "cam1", "cam3's tracks under key cam1", serialize(realTracks("cam3", now))});
  v.push_back({bus::Topic::Tracks2D, "cam1", "cam1's tracks from an hour ahead", serialize(realTracks("cam1", now + hour))});
  v.push_back({bus::Topic::Tracks2D, "cam9", "tracks of an unknown camera from an hour ahead",
               serialize(realTracks("cam9", now + hour))});
  return v;
}

// The latest status of `node` received before wall time `before`.
const msg::NodeStatus* statusBefore(const Observed& run, const std::string& node, Nanos before) {
  const msg::NodeStatus* out = nullptr;
  for (const auto& s : run.statuses)
    if (s.node_id() == node && s.time_ns() < before && s.state() != msg::STOPPING) out = &s;
  return out;
}

// The Targets3D step last received before wall time `t`.
const msg::Targets3D* stepBefore(const Observed& run, Nanos t) {
  const msg::Targets3D* out = nullptr;
  for (const auto& s : run.targets)
    if (s.receive_ns < t) out = &s.msg;
  return out;
}

// Largest gap between consecutive Targets3D arrivals within [from, to) wall time, s.
double largestGap(const Observed& run, Nanos from, Nanos to) {
  Nanos last = from, gap = 0;
  for (const auto& s : run.targets) {
    if (s.receive_ns < from) continue;
    if (s.receive_ns >= to) break;
    gap = std::max(gap, s.receive_ns - last);
    last = s.receive_ns;
  }
  return toSeconds(std::max(gap, to - last));
}

long stepsWithin(const Observed& run, Nanos from, Nanos to) {
  long n = 0;
  for (const auto& s : run.targets) n += s.receive_ns >= from && s.receive_ns < to ? 1 : 0;
  return n;
}

// Walkers the cameras other than `except` see at `t_s` (a ground-truth box
// at least 30% visible), by id.
std::set<std::uint32_t> seenByOthers(const sim::World& world, double t_s, const std::string& except) {
  const int frame = static_cast<int>(std::lround(t_s * world.fps()));
  const auto gt = world.groundTruth(frame);
  std::set<std::uint32_t> out;
  for (std::size_t c = 0; c < world.cameras().size(); ++c) {
    if (world.cameras()[c].id() == except) continue;
    for (const auto& b : gt.boxes[c])
      if (b.visibility >= 0.3) out.insert(b.walker_id);
  }
  return out;
}

// Targets kept across an outage of camera `cam`: walkers present and seen by
// the other cameras both before (step `a`) and during (step `b`) the
// outage, matched to a target at both times; kept when it is the same
// target (same global id).
struct Kept {
  int eligible = 0, kept = 0;
};
Kept keptAcross(const sim::World& world, Nanos start, const msg::Targets3D& a, const msg::Targets3D& b,
                const std::string& cam) {
  const double ta = e2e::scenarioSeconds(a.time_ns(), start), tb = e2e::scenarioSeconds(b.time_ns(), start);
  const auto ma = e2e::matchWalkers(a, e2e::walkersAt(world, ta), 0.5);
  const auto mb = e2e::matchWalkers(b, e2e::walkersAt(world, tb), 0.5);
  const auto others_a = seenByOthers(world, ta, cam), others_b = seenByOthers(world, tb, cam);
  Kept k;
  for (const auto& [walker, ia] : ma) {
    if (!others_a.count(walker) || !others_b.count(walker)) continue;
    ++k.eligible;
    const auto it = mb.find(walker);
    if (it != mb.end() && b.targets(it->second).global_id() == a.targets(ia).global_id()) ++k.kept;
    else {
      auto seen = [](const msg::Target3D& x) {
        std::string out = std::to_string(x.global_id()) + " (" + msg::TargetState_Name(x.state()) + ", cameras";
        for (const auto& c : x.cameras()) out += " " + c;
        return out + ")";
      };
      std::string still = "gone";
      for (const auto& x : b.targets())
        if (x.global_id() == a.targets(ia).global_id()) still = seen(x);
      std::printf("  walker %u: target %s before, %s during; target %llu during: %s\n", walker,
                  seen(a.targets(ia)).c_str(), it == mb.end() ? "none" : seen(b.targets(it->second)).c_str(),
                  static_cast<unsigned long long>(a.targets(ia).global_id()), still.c_str());
    }
  }
  return k;
}

// The standard scenario's world, or nullptr with the reason in `error`.
std::unique_ptr<sim::World> standardWorld(std::string& error) {
  auto w = sim::World::create(sim::standardScenario(), &error);
  if (!w) return nullptr;
  return std::make_unique<sim::World>(std::move(*w));
}

struct RunDir {
  std::string dir, site, partition;
  Nanos start = 0;
};

RunDir prepare(const std::string& name, const std::string& extra_site = "") {
  RunDir r;
  r.dir = ::testing::TempDir() + "/" + name + "-" + std::to_string(getpid());
  std::filesystem::create_directories(r.dir);
  r.start = wallNs() + 5 * kNsPerSecond;  // frame 0, on every camera
  r.site = e2e::writeSite(r.dir, r.start, extra_site);
  r.partition = testing::uniquePartition();
  return r;
}

using e2e::runUntil;

// ------------------------------------------------------------ run 1

TEST(Faults, CorruptedMessagesThenTrackerRestart) {
  constexpr double kWindow = 32.0;      // scenario seconds observed
  constexpr double kBurstAt = 4.0;      // corrupted messages, scenario time
  constexpr double kKillAt = 12.0;      // tracker-cam2 SIGKILLed
  constexpr double kOutage = 2.5;       // then started again: longer than fusion's camera_timeout_s (2 s)
  const std::string kCam = "cam2";
  const RunDir r = prepare("faults-restart");
  ASSERT_FALSE(r.site.empty()) << "panoptes_site failed; log in " << r.dir;
  e2e::Observer observer(r.partition, true);
  e2e::Pipeline pipeline(r.dir, r.site, r.partition);
  pipeline.startAll();
  std::string error;
  auto world = standardWorld(error);
  ASSERT_TRUE(world) << error;

  // The injector: raw writers on the observer's participant (Cyclone DDS;
  // the nodes that read these topics run Fast DDS, cameras aside). Frames
  // go on cam1's channel, where cam1's camera publishes and its tracker
  // listens (the injected frames are all under key cam1).
  std::map<bus::Topic, std::unique_ptr<bus::RawWriter>> writers;
  for (const bus::Topic t : {bus::Topic::Frames, bus::Topic::Tracks2D, bus::Topic::Targets3D, bus::Topic::Alarms,
                             bus::Topic::Status})
    writers[t] = observer.participant().createWriter(t, t == bus::Topic::Frames ? "cam1" : "");
  // Readers: frames on cam1's channel: tracker-cam1 (the other trackers
  // listen to their own cameras only; the alarm node keeps no frames in
  // this site); tracks2d: fusion + observer; targets3d: alarm + observer;
  // alarms: observer; status: alarm + observer.
  const std::map<bus::Topic, int> readers = {{bus::Topic::Frames, 1}, {bus::Topic::Tracks2D, 2},
                                             {bus::Topic::Targets3D, 2}, {bus::Topic::Alarms, 1},
                                             {bus::Topic::Status, 2}};
  std::string why;
  ASSERT_TRUE(e2e::waitReady(observer, 10, 60s, &why)) << "the pipeline did not come up within 60 s (" << why
                                                       << "); logs in " << r.dir;
  const Nanos ready_ns = wallNs();
  const double ready_s = e2e::scenarioSeconds(ready_ns, r.start);
  std::printf("pipeline ready at scenario %.2f s\n", ready_s);
  ASSERT_LT(ready_s, 30.0) << "the nodes took too long to start (machine overloaded?): the scenario's 60 s would end "
                              "before the faults are done";
  ASSERT_TRUE(runUntil(pipeline, std::max(r.start + fromSeconds(kBurstAt), ready_ns)));
  for (const auto& [t, n] : readers)
    ASSERT_TRUE(testing::waitUntil([&] { return writers[t]->matchedReaders() >= n; }, 10s))
        << bus::spec(t).name << ": " << writers[t]->matchedReaders() << " reader(s) matched, want " << n;
  EXPECT_EQ(writers[bus::Topic::Frames]->matchedReaders(), 1) << "only cam1's tracker listens on cam1's channel";

  const auto bad = corruptions(wallNs());
  const auto wrong = lies(wallNs());
  std::map<bus::Topic, std::uint64_t> injected;  // corrupted: refused by every subscriber
  std::map<bus::Topic, std::uint64_t> elements;  // one bad element: dropped by every subscriber, the rest taken
  std::map<bus::Topic, std::uint64_t> misplaced;  // valid but lying: refused by the nodes
  const Nanos burst_from = wallNs();
  std::uint64_t seq = 1u << 30;  // far from the real publishers' sequences
  for (const auto* list : {&bad, &wrong})
    for (const auto& i : *list) {
      const int v = verdictOf(i);
      if (list == &bad) ASSERT_NE(v, 0) << "not a corrupted payload: " << i.what;
      else ASSERT_EQ(v, 0) << "not a valid payload: " << i.what;
      writers[i.topic]->write(i.key, ++seq, wallNs(), wallNs(), i.payload);
      ++(list == &wrong ? misplaced : v < 0 ? injected : elements)[i.topic];
      std::this_thread::sleep_for(30ms);  // keep-last writers: do not replace what is not yet delivered
    }
  const Nanos burst_to = wallNs();
  std::printf("burst: %zu corrupted (%zu with one bad element) and %zu lying messages in %.2f s\n", bad.size(),
              static_cast<std::size_t>(elements[bus::Topic::Tracks2D] + elements[bus::Topic::Targets3D]), wrong.size(),
              toSeconds(burst_to - burst_from));
  for (auto& [t, w] : writers) w->flush(2000ms);

  // Tracker restart.
  // Kill when at least two walkers are in the area through the outage (so
  // there are targets to keep), at 12 s or a little later on a slow machine.
  double kill_s = std::max(kKillAt, e2e::scenarioSeconds(burst_to, r.start) + 3.0);
  while (kill_s < 45.0 && (e2e::walkersAt(*world, kill_s).size() < 2 || e2e::walkersAt(*world, kill_s + kOutage).size() < 2))
    kill_s += 0.5;
  ASSERT_TRUE(runUntil(pipeline, r.start + fromSeconds(kill_s)));
  const Nanos kill_ns = wallNs();
  pipeline.kill("tracker-" + kCam);
  ASSERT_TRUE(runUntil(pipeline, kill_ns + fromSeconds(kOutage), {"tracker-" + kCam}));
  const Nanos restart_ns = wallNs();
  pipeline.start("tracker-" + kCam);
  // The window: the scenario's first 32 s, or longer when the machine was
  // slow to start the nodes (10 s after the restart at least).
  const double window_s = std::max(kWindow, e2e::scenarioSeconds(restart_ns, r.start) + 10.0);
  ASSERT_TRUE(runUntil(pipeline, r.start + fromSeconds(window_s + 1)));
  const auto unclean = pipeline.stopAll();
  EXPECT_TRUE(unclean.empty()) << unclean.front() << " did not stop cleanly; logs in " << r.dir;
  const Observed run = observer.snapshot();

  // ---- corrupted messages: counted where they arrive, nothing stops.
  // A subscription counter of `node`'s last status before the kill (-1 when none).
  auto counterAt = [&](const std::string& node, const std::string& topic, auto field) -> long {
    const msg::NodeStatus* s = statusBefore(run, node, kill_ns);
    const msg::TopicCounters* c = s ? e2e::counters(*s, topic, "sub") : nullptr;
    return c ? static_cast<long>((c->*field)()) : -1;
  };
  auto malformedAt = [&](const std::string& node, const std::string& topic) {
    return counterAt(node, topic, &msg::TopicCounters::malformed);
  };
  const long at_tracker = malformedAt("tracker-cam1", "panoptes/frames");
  const long at_fusion = malformedAt("fusion", "panoptes/tracks2d");
  const long at_alarm = malformedAt("alarm", "panoptes/targets3d");
  const long other_trackers = malformedAt("tracker-cam3", "panoptes/frames");
  auto droppedAt = [&](const std::string& node, const std::string& topic) {
    return counterAt(node, topic, &msg::TopicCounters::elements_dropped);
  };
  const long fusion_elements = droppedAt("fusion", "panoptes/tracks2d");
  const long alarm_elements = droppedAt("alarm", "panoptes/targets3d");
  std::printf("bad elements dropped, the rest of their message taken: fusion tracks %ld of %llu, alarm targets %ld of "
              "%llu, observer targets %llu\n",
              fusion_elements, static_cast<unsigned long long>(elements[bus::Topic::Tracks2D]), alarm_elements,
              static_cast<unsigned long long>(elements[bus::Topic::Targets3D]),
              static_cast<unsigned long long>(observer.targetStats().elements_dropped));
  EXPECT_EQ(fusion_elements, static_cast<long>(elements[bus::Topic::Tracks2D]));
  EXPECT_EQ(alarm_elements, static_cast<long>(elements[bus::Topic::Targets3D]));
  EXPECT_EQ(observer.targetStats().elements_dropped, elements[bus::Topic::Targets3D]);
  std::printf("malformed counted: tracker-cam1 frames %ld of %llu+%llu, fusion tracks2d %ld of %llu+%llu, alarm targets3d %ld of "
              "%llu, observer targets3d %llu, alarms %llu of %llu, status %llu of %llu; tracker-cam3 frames %ld\n",
              at_tracker, static_cast<unsigned long long>(injected[bus::Topic::Frames]),
              static_cast<unsigned long long>(misplaced[bus::Topic::Frames]), at_fusion,
              static_cast<unsigned long long>(injected[bus::Topic::Tracks2D]),
              static_cast<unsigned long long>(misplaced[bus::Topic::Tracks2D]), at_alarm,
              static_cast<unsigned long long>(injected[bus::Topic::Targets3D]),
              static_cast<unsigned long long>(observer.targetStats().malformed),
              static_cast<unsigned long long>(observer.alarmStats().malformed),
              static_cast<unsigned long long>(injected[bus::Topic::Alarms]),
              static_cast<unsigned long long>(observer.statusStats().malformed),
              static_cast<unsigned long long>(injected[bus::Topic::Status]), other_trackers);
  // Reliable topics deliver every one. Frames are best effort with a
  // history of 2 per camera (a late frame is worth nothing): injected on
  // cam1's instance beside its real frames, some are pushed out before a
  // busy tracker takes them (6-11 of 11 arrived in runs at load 10-20);
  // what arrives is counted.
  const long want_fusion = static_cast<long>(injected[bus::Topic::Tracks2D] + misplaced[bus::Topic::Tracks2D]);
  const long want_tracker = static_cast<long>(injected[bus::Topic::Frames] + misplaced[bus::Topic::Frames]);
  EXPECT_EQ(at_fusion, want_fusion) << "fusion: malformed tracks2d counted (corrupted and under the wrong key)";
  // The steps that kept their other targets then meet the alarm node's
  // step gate: made before the burst, they are older than its last step
  // by the time they arrive and are refused as behind (counted too).
  EXPECT_GE(at_alarm, static_cast<long>(injected[bus::Topic::Targets3D])) << "alarm: malformed targets3d counted";
  EXPECT_LE(at_alarm, static_cast<long>(injected[bus::Topic::Targets3D] + elements[bus::Topic::Targets3D]));
  EXPECT_EQ(observer.targetStats().malformed, injected[bus::Topic::Targets3D]);
  EXPECT_EQ(observer.alarmStats().malformed, injected[bus::Topic::Alarms]);
  EXPECT_EQ(observer.statusStats().malformed, injected[bus::Topic::Status]);
  EXPECT_GE(at_tracker, 1) << "tracker-cam1: malformed frames counted (corrupted and lying)";
  EXPECT_LE(at_tracker, want_tracker);
  EXPECT_EQ(other_trackers, 0) << "a tracker parses only its own camera's frames";
  // The output went on through the burst: fusion steps at 15 Hz; a gap
  // stays well under fusion's camera timeout (2 s), which a stall would
  // reach (0.07-0.26 s measured at load 10-20; 1.07 s and then none at all
  // with the fusion adapter before it refused Tracks2D from the future).
  constexpr double kMaxGap = 1.0;
  const double burst_gap = largestGap(run, burst_from, burst_to + kNsPerSecond);
  std::printf("burst: largest gap between Targets3D %.3f s\n", burst_gap);
  EXPECT_LT(burst_gap, kMaxGap);

  // ---- tracker restart.
  // Meanwhile fusion steps on at its rate (15 Hz; >= 10 Hz allowed on a
  // loaded machine) with no gap longer than a few steps.
  const Nanos back_from = restart_ns;
  const double outage_s = toSeconds(back_from - kill_ns);
  const long outage_steps = stepsWithin(run, kill_ns, back_from);
  const double outage_gap = largestGap(run, kill_ns, back_from);
  std::printf("restart: %s down %.2f s: %ld Targets3D (%.1f Hz), largest gap %.3f s\n", kCam.c_str(), outage_s,
              outage_steps, static_cast<double>(outage_steps) / outage_s, outage_gap);
  EXPECT_GT(static_cast<double>(outage_steps), 10.0 * outage_s);
  EXPECT_LT(outage_gap, kMaxGap);
  // Fusion said it lost cam2.
  const msg::NodeStatus* during = statusBefore(run, "fusion", back_from);
  ASSERT_NE(during, nullptr);
  std::printf("restart: fusion status during the outage: %s '%s', cameras_used %.0f\n",
              msg::NodeState_Name(during->state()).c_str(), during->detail().c_str(), e2e::metric(*during, "cameras_used"));
  EXPECT_EQ(during->state(), msg::DEGRADED);
  EXPECT_NE(during->detail().find(kCam), std::string::npos);
  // The targets the other cameras see are kept (same global id) from just
  // before the kill to the end of the outage.
  const msg::Targets3D* before = stepBefore(run, kill_ns);
  const msg::Targets3D* late = stepBefore(run, back_from);
  ASSERT_TRUE(before && late);
  const Kept kept = keptAcross(*world, r.start, *before, *late, kCam);
  std::printf("restart: %d of %d targets seen by other cameras kept across the outage\n", kept.kept, kept.eligible);
  ASSERT_GT(kept.eligible, 0);
  EXPECT_GE(kept.kept, kept.eligible - 1) << "at most one identity may be lost (two walkers crossing)";
  const eval::Accuracy outage_acc =
      e2e::accuracy(run.targets, *world, r.start, e2e::scenarioSeconds(kill_ns, r.start) + 0.5,
                    e2e::scenarioSeconds(back_from, r.start));
  e2e::print("restart: 3-D during the outage", outage_acc);
  EXPECT_GT(outage_acc.recall, 0.6);

  // Fusion takes cam2 back: first Tracks2D of the new tracker, first step
  // that uses cam2 (its CameraTiming), first target cam2 saw.
  Nanos first_tracks = 0, first_confirmed = 0, first_used = 0, first_target = 0;
  for (const auto& t : run.tracks)
    if (t.camera_id == kCam && t.receive_ns > back_from) {
      if (!first_tracks) first_tracks = t.receive_ns;
      if (!first_confirmed && t.confirmed > 0) first_confirmed = t.receive_ns;
    }
  ASSERT_NE(first_tracks, 0) << "the restarted tracker published nothing";
  for (const auto& s : run.targets) {
    if (s.receive_ns <= first_tracks) continue;
    for (const auto& c : s.msg.cameras())
      if (!first_used && c.camera_id() == kCam && c.used()) first_used = s.receive_ns;
    for (const auto& x : s.msg.targets())
      if (!first_target && eval::isReported(x) &&
          std::find(x.cameras().begin(), x.cameras().end(), kCam) != x.cameras().end())
        first_target = s.receive_ns;
  }
  ASSERT_NE(first_used, 0) << "fusion never used " << kCam << " again";
  ASSERT_NE(first_target, 0) << "no target seen by " << kCam << " after its tracker restarted";
  const double used_s = toSeconds(first_used - first_tracks);
  const double target_s = toSeconds(first_target - first_tracks);
  std::printf("restart: new tracker's first Tracks2D on the bus %.2f s after its start (first confirmed track %.2f s); "
              "fusion used %s %.3f s and had a target seen by it %.3f s after that first Tracks2D (%.2f s after the "
              "restart)\n",
              toSeconds(first_tracks - restart_ns), first_confirmed ? toSeconds(first_confirmed - restart_ns) : -1.0,
              kCam.c_str(), used_s, target_s, toSeconds(first_target - restart_ns));
  // Both include the time fusion's participant takes to discover the new
  // tracker's writer (the observer's discovery of it is independent).
  EXPECT_LT(used_s, 2.0) << "fusion takes the camera back within 2 s (issue 7)";
  EXPECT_LT(target_s, 2.0) << "fusion takes the camera back within 2 s (issue 7)";
  // ... and keeps it: over the 3 s after, cam2 is used in about as many
  // steps as the other cameras (on a loaded machine any tracker lagging more
  // than latency_budget_s + sync_window_s behind is left out of a step, so
  // no camera is used in every one).
  std::map<std::string, int> used_steps;
  int steps_after = 0;
  for (const auto& s : run.targets) {
    if (s.receive_ns < first_used || s.receive_ns >= first_used + 3 * kNsPerSecond) continue;
    ++steps_after;
    for (const auto& c : s.msg.cameras())
      if (c.used()) ++used_steps[c.camera_id()];
  }
  int best_other = 0;
  std::string shares;
  for (const auto& cam : e2e::cameraIds()) {
    if (cam != kCam) best_other = std::max(best_other, used_steps[cam]);
    shares += " " + cam + " " + std::to_string(used_steps[cam]);
  }
  std::printf("restart: steps using each camera in the 3 s after (of %d):%s\n", steps_after, shares.c_str());
  EXPECT_GE(2 * used_steps[kCam], best_other) << kCam << " is used in fewer than half as many steps as another camera";

  // ---- the whole window: 3-D accuracy and the alarms, each exactly once.
  // From 2 s after the pipeline was up (background models warm up).
  const double from_s = std::max(2.0, ready_s + 2.0);
  const eval::Accuracy acc = e2e::accuracy(run.targets, *world, r.start, from_s, window_s + 1);
  e2e::print("faults 3-D (whole run)", acc);
  EXPECT_LT(acc.rmse_m, 0.30);   // the pipeline test's thresholds: the faults must not
  EXPECT_GT(acc.recall, 0.75); // cost the run its accuracy
  const e2e::AlarmMatch alarms = e2e::matchAlarms(*world, run.alarms, r.start, window_s, from_s);
  e2e::print("faults alarms", alarms);
  // With the pipeline up at ~3 s, the window holds 5 events (3 before the
  // restart, 2 after); fewer when the machine was slow to start the nodes.
  ASSERT_GT(alarms.expected, 0);
  EXPECT_GE(alarms.found, alarms.expected - 1) << "at most one expected alarm may be missed, as in pipeline_test";
  // Across the restart: no event reported twice from the kill to 10 s after
  // the restart (a target of the restarted camera's walkers given a new id
  // would raise its alarm again). Duplicates elsewhere are printed above;
  // they come from identity switches of the fusion core unrelated to the
  // fault (seen once: the runner, walker 6, at 28.5 s).
  const double kill_at_s = e2e::scenarioSeconds(kill_ns, r.start), restart_at_s = e2e::scenarioSeconds(restart_ns, r.start);
  const long across = std::count_if(alarms.duplicate_times.begin(), alarms.duplicate_times.end(),
                                    [&](double t) { return t >= kill_at_s && t <= restart_at_s + 10.0; });
  std::printf("faults alarms: %ld duplicate(s) between the kill (%.1f s) and 10 s after the restart (%.1f s)\n", across,
              kill_at_s, restart_at_s);
  EXPECT_EQ(across, 0) << "an event reported twice across the tracker restart";
}

// ------------------------------------------------------------ run 2

TEST(Faults, CameraStops) {
  constexpr double kWindow = 24.0;
  constexpr double kStopAt = 10.0;
  constexpr double kHealthTimeout = 3.0;
  const std::string kCam = "cam3";
  // A camera-health rule on every camera (the standard site has none).
  const RunDir r = prepare("faults-camera",
                        "rules { id: \"r_health\" kind: RULE_CAMERA_HEALTH timeout_s: 3 debounce_s: 0 cooldown_s: 0 }");
  ASSERT_FALSE(r.site.empty()) << "panoptes_site failed; log in " << r.dir;
  e2e::Observer observer(r.partition, false);
  e2e::Pipeline pipeline(r.dir, r.site, r.partition);
  pipeline.startAll();
  std::string error;
  auto world = standardWorld(error);
  ASSERT_TRUE(world) << error;
  std::string why;
  ASSERT_TRUE(e2e::waitReady(observer, 10, 60s, &why)) << "the pipeline did not come up within 60 s (" << why
                                                       << "); logs in " << r.dir;
  const Nanos ready_ns = wallNs();
  std::printf("pipeline ready at scenario %.2f s\n", e2e::scenarioSeconds(ready_ns, r.start));
  ASSERT_LT(e2e::scenarioSeconds(ready_ns, r.start), 40.0) << "the nodes took too long to start (machine overloaded?)";
  ASSERT_TRUE(runUntil(pipeline, std::max(r.start + fromSeconds(kStopAt), ready_ns + 3 * kNsPerSecond)));
  const Nanos stop_ns = wallNs();
  pipeline.kill("camera-" + kCam);
  const Nanos end_ns = std::max(r.start + fromSeconds(kWindow), stop_ns + 12 * kNsPerSecond);
  ASSERT_TRUE(runUntil(pipeline, end_ns, {"camera-" + kCam}));
  const Observed run = observer.snapshot();
  const auto unclean = pipeline.stopAll();
  EXPECT_TRUE(unclean.empty()) << unclean.front() << " did not stop cleanly; logs in " << r.dir;

  // The health alarm: raised for cam3 once its silence reaches the rule's
  // timeout (its last RUNNING status came at most 1 s before the kill), and
  // for no other camera once the pipeline was up (while nodes start on a
  // loaded machine a camera may well be silent for 3 s: that alarm is right).
  Nanos raised = 0;
  int others = 0, raised_count = 0;
  for (const auto& a : run.alarms) {
    if (a.msg.rule_id() != "r_health" || a.msg.state() != msg::RAISED || a.receive_ns < ready_ns) continue;
    const std::string cam = a.msg.evidence().cameras_size() ? a.msg.evidence().cameras(0) : "";
    if (cam == kCam) {
      if (a.receive_ns < stop_ns) {
        ++others;  // before the stop: as wrong as for another camera
        continue;
      }
      ++raised_count;
      if (!raised) raised = a.receive_ns;
    } else {
      ++others;
      std::printf("camera health alarm for %s: %s\n", cam.c_str(), a.msg.message().c_str());
    }
  }
  ASSERT_NE(raised, 0) << "no camera-health alarm for " << kCam;
  const double after_s = toSeconds(raised - stop_ns);
  std::printf("camera stop: health alarm for %s %.2f s after the kill (rule timeout %.0f s); %d for other cameras\n",
              kCam.c_str(), after_s, kHealthTimeout, others);
  EXPECT_GT(after_s, kHealthTimeout - 1.0 - 0.1) << "raised before the camera was silent for the timeout";
  EXPECT_LT(after_s, kHealthTimeout + 1.5) << "timeout + one status period + a margin";
  EXPECT_EQ(raised_count, 1);
  EXPECT_EQ(others, 0);

  // Fusion degrades: DEGRADED naming cam3, three cameras used, steps go on.
  const msg::NodeStatus* fusion = statusBefore(run, "fusion", wallNs());
  ASSERT_NE(fusion, nullptr);
  std::printf("camera stop: fusion %s '%s', cameras_used %.0f\n", msg::NodeState_Name(fusion->state()).c_str(),
              fusion->detail().c_str(), e2e::metric(*fusion, "cameras_used"));
  EXPECT_EQ(fusion->state(), msg::DEGRADED);
  EXPECT_NE(fusion->detail().find(kCam), std::string::npos);
  EXPECT_LE(e2e::metric(*fusion, "cameras_used"), 3);  // cam3 not among them (fewer if a tracker lags on a loaded machine)
  int cam3_used = 0;  // a camera that is gone is in no step from a camera timeout after
  for (const auto& s : run.targets)
    if (s.receive_ns > stop_ns + 3 * kNsPerSecond)
      for (const auto& c : s.msg.cameras()) cam3_used += c.camera_id() == kCam && c.used() ? 1 : 0;
  EXPECT_EQ(cam3_used, 0);
  const msg::NodeStatus* tracker = statusBefore(run, "tracker-" + kCam, wallNs());
  ASSERT_NE(tracker, nullptr);
  EXPECT_EQ(tracker->state(), msg::DEGRADED) << tracker->detail();
  const long steps = stepsWithin(run, stop_ns, end_ns);
  const double gap = largestGap(run, stop_ns, end_ns);
  std::printf("camera stop: %ld Targets3D in the %.1f s after, largest gap %.3f s\n", steps, toSeconds(end_ns - stop_ns),
              gap);
  EXPECT_GT(static_cast<double>(steps), 10.0 * toSeconds(end_ns - stop_ns));
  EXPECT_LT(gap, 1.0);  // well under fusion's camera timeout (2 s), as in run 1
  // ... without losing the targets the other cameras see.
  const msg::Targets3D* before = stepBefore(run, stop_ns);
  const msg::Targets3D* later = stepBefore(run, stop_ns + 4 * kNsPerSecond);
  ASSERT_TRUE(before && later);
  const Kept kept = keptAcross(*world, r.start, *before, *later, kCam);
  std::printf("camera stop: %d of %d targets seen by other cameras kept 4 s after the stop\n", kept.kept, kept.eligible);
  ASSERT_GT(kept.eligible, 0);
  EXPECT_GE(kept.kept, kept.eligible - 1) << "at most one identity may be lost (two walkers crossing)";
  const eval::Accuracy acc = e2e::accuracy(run.targets, *world, r.start, e2e::scenarioSeconds(stop_ns, r.start) + 0.5,
                                          e2e::scenarioSeconds(end_ns, r.start));
  e2e::print("camera stop: 3-D after the stop", acc);
  EXPECT_GT(acc.recall, 0.6);
}

// ------------------------------------------------------------ alarm_node alone

// alarm_node steps its engine on each Targets3D's time. One Targets3D that
// parses and passes the bus's checks but carries a time an hour ahead must
// not move the engine into the future: there every target is gone and
// every camera silent for an hour (camera-health alarms for all), and back
// in the present each target is new again (its zone alarm raised a second
// time). alarm_node runs as a real process; the test publishes the camera
// nodes' status and fusion's Targets3D (one target standing in the
// restricted zone) at their real rates.
TEST(Faults, AlarmNodeRefusesATargets3DFromTheFuture) {
  const RunDir r = prepare("faults-alarm",
                        "rules { id: \"r_health\" kind: RULE_CAMERA_HEALTH timeout_s: 3 debounce_s: 0 cooldown_s: 0 }");
  ASSERT_FALSE(r.site.empty()) << "panoptes_site failed; log in " << r.dir;
  e2e::Observer observer(r.partition, false);
  bus::Publisher<msg::Targets3D> targets(observer.participant(), bus::Topic::Targets3D);
  bus::Publisher<msg::NodeStatus> status(observer.participant(), bus::Topic::Status);
  testing::Process alarm({e2e::bin("alarm_node"), "--config", r.site, "--dds", "fastdds", "--domain",
                          std::to_string(testing::testDomain()), "--partition", r.partition},
                         {}, r.dir + "/alarm.log");
  ASSERT_TRUE(testing::waitUntil([&] { return targets.matchedReaders() >= 2 && status.matchedReaders() >= 2; }, 15s))
      << "alarm_node did not match; log in " << r.dir;
  auto step = [&](Nanos t, bool with_target) {
    msg::Targets3D m = realTargets(t);
    if (!with_target) m.clear_targets();
    else {
      m.mutable_targets(0)->mutable_position()->set_x(10.0);  // inside "restricted"
      m.mutable_targets(0)->mutable_position()->set_y(6.0);
      m.mutable_targets(0)->set_global_id(7);
      m.mutable_targets(0)->set_first_seen_ns(t);
    }
    targets.publish(m, "", t);
  };
  auto cameras = [&] {
    for (const auto& cam : e2e::cameraIds()) {
      msg::NodeStatus s = realStatus(wallNs());
      s.set_node_id("camera-" + cam);
      s.set_camera_id(cam);
      status.publish(s, s.node_id(), s.time_ns());
    }
  };
  const Nanos t0 = wallNs();
  Nanos last_status = 0;
  bool injected = false;
  while (wallNs() < t0 + 7 * kNsPerSecond && alarm.running()) {
    const Nanos now = wallNs();
    if (now - last_status >= kNsPerSecond) {
      cameras();
      last_status = now;
    }
    if (!injected && now > t0 + 3 * kNsPerSecond) {
      step(now + 3600 * kNsPerSecond, false);
      injected = true;
    }
    step(now, true);
    std::this_thread::sleep_for(66ms);
  }
  ASSERT_TRUE(alarm.running()) << "alarm_node died; log in " << r.dir;
  std::this_thread::sleep_for(1500ms);  // a status period for the counters
  const Observed run = observer.snapshot();
  alarm.signal(SIGTERM);
  EXPECT_EQ(alarm.wait(5s), 0);
  int zone_raised = 0, health_raised = 0;
  for (const auto& a : run.alarms) {
    if (a.msg.state() != msg::RAISED) continue;
    if (a.msg.rule_id() == "r_restricted") ++zone_raised;
    if (a.msg.rule_id() == "r_health") {
      ++health_raised;
      std::printf("  camera health: %s\n", a.msg.message().c_str());
    }
  }
  const msg::NodeStatus* st = statusBefore(run, "alarm", wallNs());
  const msg::TopicCounters* c = st ? e2e::counters(*st, "panoptes/targets3d", "sub") : nullptr;
  std::printf("alarm_node with a Targets3D an hour ahead: zone alarm raised %d time(s), camera-health alarms %d, "
              "targets3d malformed counted %lld\n",
              zone_raised, health_raised, c ? static_cast<long long>(c->malformed()) : -1LL);
  EXPECT_EQ(zone_raised, 1) << "the target standing in the zone is one intrusion";
  EXPECT_EQ(health_raised, 0) << "every camera reported RUNNING every second";
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->malformed(), 1u) << "the Targets3D from the future is refused and counted";
}

}  // namespace
}  // namespace panoptes
