// Rolling upgrades over the bus (issue 13 item 5): the ten node processes
// of the standard pipeline, each node kind in a DDS partition of its own,
// joined by a relay that plays the next release at every hop. The relay
// reads each payload an older node sends with the newer schema (the
// committed .proto plus added fields, tests/support/newer_schema.hpp): the
// newer reader must find every field the older node set and none of its
// own (fields missing); it then sends the payload on as the next release
// writes it, with the added fields set in every message, to the nodes
// downstream (fields they do not know). Every node kind (tracker, fusion,
// alarm, and the observer as a console would) reads only newer payloads,
// and every node kind's output (camera, tracker, fusion, alarm) is read by
// the newer release. Relay participants are on the other vendor than the
// nodes they read, so every hop also crosses vendors.
//
// Must hold: nothing the nodes send is misread by the newer schema; no
// node refuses a newer payload (malformed counters at 0); the pipeline's
// output meets the pipeline test's figures (3-D accuracy, expected alarms).
#include <fstream>

#include <gtest/gtest.h>

#include "e2e/e2e_support.hpp"
#include "panoptes/frame.pb.h"
#include "support/newer_schema.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

// The next release between partitions: samples of a topic read in one
// partition, checked and upgraded, written to one or more others under the
// same key, sequence number and capture time.
class NewerRelay {
 public:
  NewerRelay()
      : newer_({msg::Frame::descriptor(), msg::Tracks2D::descriptor(), msg::Targets3D::descriptor(),
                msg::Alarm::descriptor(), msg::NodeStatus::descriptor()}) {}
  ~NewerRelay() {
    readers_.clear();  // no callback runs once the writers go
    writers_.clear();
    participants_.clear();
  }

  // `only_key`: relay that key alone (a partition where the relay writes
  // too: it must not read back what it wrote).
  void route(bus::Topic topic, const std::string& from, const std::vector<std::string>& to,
             const std::string& only_key = {}) {
    const auto& spec = bus::spec(topic);
    std::vector<std::map<std::string, std::unique_ptr<bus::RawWriter>>*> out;
    for (const auto& p : to) {
      auto& by_channel = writers_[{topic, from, p}];
      // Frames go on each camera's channel, the rest on none.
      if (topic == bus::Topic::Frames)
        for (const auto& cam : e2e::cameraIds()) by_channel[cam] = participant(p).createWriter(topic, cam);
      else
        by_channel[""] = participant(p).createWriter(topic);
      out.push_back(&by_channel);
    }
    const std::string type(spec.payload);
    const std::string name(spec.name);
    readers_.push_back(participant(from).createReader(topic, bus::Channels::all(), [this, topic, type, name, out, only_key](const bus::RawSample& s) {
      if (!only_key.empty() && s.key != only_key) return;
      const std::string_view bytes(reinterpret_cast<const char*>(s.payload.data()), s.payload.size());
      std::string why = newer_.readOlder(type, bytes);
      std::string next = why.empty() ? newer_.upgrade(type, bytes, &why) : std::string();
      {
        std::lock_guard lock(mutex_);
        ++read_[name];
        if (!why.empty()) {
          ++misread_[name];
          if (first_problem_.empty()) first_problem_ = name + " key '" + std::string(s.key) + "': " + why;
          return;
        }
      }
      const std::span<const std::uint8_t> payload(reinterpret_cast<const std::uint8_t*>(next.data()), next.size());
      for (auto* by_channel : out) {
        auto it = by_channel->find(topic == bus::Topic::Frames ? std::string(s.key) : std::string());
        if (it == by_channel->end()) continue;
        if (it->second->write(s.key, s.seq, s.stamp_ns, s.sent_ns, payload)) {
          std::lock_guard lock(mutex_);
          ++written_[name];
        }
      }
    }));
  }

  std::map<std::string, long> read() {
    std::lock_guard lock(mutex_);
    return read_;
  }
  std::map<std::string, long> written() {
    std::lock_guard lock(mutex_);
    return written_;
  }
  long misread() {
    std::lock_guard lock(mutex_);
    long n = 0;
    for (const auto& [topic, k] : misread_) n += k;
    return n;
  }
  std::string firstProblem() {
    std::lock_guard lock(mutex_);
    return first_problem_;
  }

 private:
  bus::Participant& participant(const std::string& partition) {
    auto& p = participants_[partition];
    if (!p) {
      // The nodes of the first partitions are on Fast DDS (cameras are on
      // Cyclone DDS): alternate, so hops cross vendors both ways.
      const bus::Vendor v = participants_.size() % 2 ? bus::Vendor::FastDds : bus::Vendor::CycloneDds;
      p = testing::openParticipant(v, partition);
    }
    return *p;
  }

  testing::NewerSchema newer_;
  std::map<std::string, std::unique_ptr<bus::Participant>> participants_;
  std::map<std::tuple<bus::Topic, std::string, std::string>, std::map<std::string, std::unique_ptr<bus::RawWriter>>> writers_;
  std::vector<std::unique_ptr<bus::RawReader>> readers_;
  std::mutex mutex_;
  std::map<std::string, long> read_, written_, misread_;
  std::string first_problem_;
};

TEST(RollingUpgrade, EveryNodeKindReadsTheNextReleaseAndIsReadByIt) {
  const double kScenarioSeconds = 30.0;
  const std::string dir = ::testing::TempDir() + "/upgrade-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const Nanos start = wallNs() + 6 * kNsPerSecond;
  const std::string site = e2e::writeSite(dir, start);
  ASSERT_FALSE(site.empty()) << "panoptes_site failed; log in " << dir;
  const std::string observed = testing::uniquePartition();
  const std::string cam = observed + "-cam", trk = observed + "-trk", fus = observed + "-fus", alm = observed + "-alm";

  NewerRelay relay;
  relay.route(bus::Topic::Frames, cam, {trk, alm});  // trackers, and the alarm node's snapshots
  relay.route(bus::Topic::Tracks2D, trk, {fus});
  relay.route(bus::Topic::Targets3D, fus, {alm, observed});
  relay.route(bus::Topic::Alarms, alm, {observed});
  for (const auto& p : {cam, trk, fus}) relay.route(bus::Topic::Status, p, {alm, observed});  // camera health
  relay.route(bus::Topic::Status, alm, {observed}, "alarm");

  e2e::Observer observer(observed, false);
  e2e::Pipeline pipeline(dir, site, observed);
  pipeline.partitionOf("camera", cam);
  pipeline.partitionOf("tracker", trk);
  pipeline.partitionOf("fusion", fus);
  pipeline.partitionOf("alarm", alm);
  pipeline.startAll();
  std::string why;
  ASSERT_TRUE(e2e::waitReady(observer, 10, 60s, &why)) << "the pipeline did not come up within 60 s (" << why
                                                       << "); relay: " << relay.firstProblem() << "; logs in " << dir;
  const double from_s = std::max(2.0, e2e::scenarioSeconds(wallNs(), start) + 2.0);
  std::printf("upgrade: pipeline up at scenario %.2f s\n", from_s - 2.0);
  ASSERT_LT(from_s, kScenarioSeconds - 15) << "the nodes took too long to start (machine overloaded?)";
  const Nanos end = start + fromSeconds(kScenarioSeconds);
  ASSERT_TRUE(e2e::runUntil(pipeline, end + kNsPerSecond));
  const e2e::Observed run = observer.snapshot();
  const auto unclean = pipeline.stopAll();
  EXPECT_TRUE(unclean.empty()) << unclean.front() << " did not stop cleanly; logs in " << dir;

  // The newer release read every payload of the older nodes as they meant it.
  const auto read = relay.read();
  const auto written = relay.written();
  for (const auto& [topic, n] : read)
    std::printf("upgrade: %s: %ld read by the newer release, %ld written on\n", topic.c_str(), n,
                written.count(topic) ? written.at(topic) : 0L);
  EXPECT_EQ(relay.misread(), 0) << relay.firstProblem();
  for (const char* topic : {"panoptes/frames", "panoptes/tracks2d", "panoptes/targets3d", "panoptes/alarms", "panoptes/status"})
    EXPECT_GT(written.count(topic) ? written.at(topic) : 0L, 0L) << topic << ": nothing went through the next release";

  // The older nodes took the newer payloads: none refused, and what they
  // received still carries the fields they do not know.
  auto malformed = [&](const std::string& node, const std::string& topic) -> long {
    const auto it = run.status.find(node);
    if (it == run.status.end()) return -1;
    const auto* c = e2e::counters(it->second, topic, "sub");
    return c ? static_cast<long>(c->malformed()) : -1;
  };
  for (const auto& c : e2e::cameraIds()) EXPECT_EQ(malformed("tracker-" + c, "panoptes/frames"), 0) << c;
  EXPECT_EQ(malformed("fusion", "panoptes/tracks2d"), 0);
  EXPECT_EQ(malformed("alarm", "panoptes/targets3d"), 0);
  EXPECT_EQ(malformed("alarm", "panoptes/status"), 0);
  ASSERT_FALSE(run.targets.empty());
  EXPECT_FALSE(run.targets.back().msg.GetReflection()->GetUnknownFields(run.targets.back().msg).empty());
  EXPECT_EQ(observer.targetStats().malformed + observer.alarmStats().malformed + observer.statusStats().malformed, 0u);

  // And the pipeline works as it does in one release.
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  ASSERT_TRUE(world) << error;
  const e2e::AlarmMatch alarms = e2e::expectStandardRun("upgrade", run, *world, start, from_s, kScenarioSeconds);
  for (int i : alarms.report.false_alarms) {
    const auto& a = run.alarms[static_cast<std::size_t>(i)].msg;
    std::printf("  other: %s (%s) %s\n", a.rule_id().c_str(), msg::AlarmState_Name(a.state()).c_str(), a.message().c_str());
  }
}

}  // namespace
}  // namespace panoptes
