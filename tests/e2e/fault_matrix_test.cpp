// The fault matrix (issue 13 item 4): the ten node processes of the
// standard pipeline with three real alarm receivers on 127.0.0.1 (the
// JSON-lines file, a mosquitto broker with a persistent subscriber, an HTTP
// webhook receiver), one fault per run, each run bounded in time:
//
//   KillCamera, KillTracker, KillFusion, KillAlarm: the node SIGKILLed at
//     scenario 11 s (two zone alarms active) and started again 2 s later;
//   BrokerDown: the broker stopped for 30 s from 11 s, then started again;
//   WebhookDown: the webhook receiver down for 30 s, then back;
//   OutboxDiskFull: the outboxes' disk (a 4 MiB tmpfs the test mounts, as
//     root) filled for 10 s from scenario 7 s, then freed.
//
// Must hold in each: every alarm message (idempotency key) that any
// receiver or the bus saw reaches every receiver, but for OutboxDiskFull
// the ones raised while the disk was full, which are counted as dropped;
// duplicates only as the same message under the same key; each alarm's
// messages in order; the scenario's expected events raised (at most one
// missed: tracker output is not ground truth).
//
// Burst1000: the alarm node alone, fed 1,000 targets entering a zone in one
// step: 1,000 alarms in one second, each at every receiver exactly once.
#include <sys/mount.h>

#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/message_differencer.h>

#include <gtest/gtest.h>

#include "e2e/e2e_support.hpp"
#include "panoptes/alarm/sinks.hpp"
#include "support/sink_receivers.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

enum class Fault { KillCamera, KillTracker, KillFusion, KillAlarm, BrokerDown, WebhookDown, OutboxDiskFull };

struct Case {
  const char* name;
  Fault fault;
};

// What one receiver got: the alarm messages in arrival order.
struct Received {
  std::string name;
  std::vector<msg::Alarm> alarms;
};

bool parseAlarm(const std::string& json, msg::Alarm* a) {
  google::protobuf::util::JsonParseOptions o;
  o.ignore_unknown_fields = true;
  return google::protobuf::util::JsonStringToMessage(json, a, o).ok();
}

// The three receivers, and the site's sinks pointing at them.
class Receivers {
 public:
  explicit Receivers(const std::string& dir) : dir_(dir), mqtt_dir_(dir + "/mqtt"), port_(testing::freePort()) {
    fs::create_directories(mqtt_dir_);
    brokerUp();
    subscriber_ = std::make_unique<testing::MqttSubscriber>(port_, "site/alarms/#", "fault-matrix-subscriber");
    ok_ = broker_ && subscriber_->waitSubscribed() && webhook_.up();
  }
  bool ok() const { return ok_; }
  // Sinks of the site (the JSON-lines one is written by panoptes_site).
  std::string sinks() const {
    return "sinks { id: \"mq\" mqtt { port: " + std::to_string(port_) +
           " topic_prefix: \"site/alarms\" client_id: \"panoptes-fault-matrix\" timeout_s: 0.5 }"
           " outbox { retry_s: 0.2 retry_max_s: 2 } }\n"
           "sinks { id: \"hook\" webhook { url: \"" + webhook_.url() + "\" timeout_s: 0.5 }"
           " outbox { retry_s: 0.2 retry_max_s: 2 } }\n";
  }
  bool brokerUp() {
    broker_ = std::make_unique<testing::Broker>(fs::path(mqtt_dir_), port_, true);
    return broker_->waitListening();
  }
  void brokerDown() { broker_.reset(); }  // SIGTERM: it saves its sessions
  testing::WebhookReceiver& webhook() { return webhook_; }

  std::vector<Received> received() const {
    std::vector<Received> out(3);
    out[0].name = "jsonl";
    std::ifstream in(dir_ + "/alarms.jsonl");
    for (std::string line; std::getline(in, line);) {
      msg::Alarm a;
      if (parseAlarm(line, &a)) out[0].alarms.push_back(a);
      else ADD_FAILURE() << "jsonl: a line that is not an alarm: " << line.substr(0, 200);
    }
    out[1].name = "mqtt";
    for (const auto& [topic, payload] : subscriber_->messages()) {
      if (topic == "site/alarms/status") continue;  // online / offline
      msg::Alarm a;
      if (parseAlarm(payload, &a)) out[1].alarms.push_back(a);
      else ADD_FAILURE() << "mqtt " << topic << ": not an alarm: " << payload.substr(0, 200);
    }
    out[2].name = "webhook";
    for (const auto& r : webhook_.requests()) {
      msg::Alarm a;
      if (!parseAlarm(r.body, &a)) {
        ADD_FAILURE() << "webhook: not an alarm: " << r.body.substr(0, 200);
        continue;
      }
      EXPECT_EQ(r.idempotency_key, a.idempotency_key()) << "the header carries the payload's key";
      out[2].alarms.push_back(a);
    }
    return out;
  }

 private:
  std::string dir_, mqtt_dir_;
  int port_;
  std::unique_ptr<testing::Broker> broker_;
  std::unique_ptr<testing::MqttSubscriber> subscriber_;
  testing::WebhookReceiver webhook_;
  bool ok_ = false;
};

std::set<std::string> keysOf(const std::vector<msg::Alarm>& alarms) {
  std::set<std::string> out;
  for (const auto& a : alarms) out.insert(a.idempotency_key());
  return out;
}

// Every key of `all` at every receiver (but those `excused`); the same
// message under a key each time; each alarm's messages in order. Prints a
// line per receiver.
void expectDelivered(const std::vector<Received>& got, const std::set<std::string>& all,
                     const std::set<std::string>& excused = {}) {
  for (const auto& r : got) {
    const auto keys = keysOf(r.alarms);
    std::vector<std::string> missing;
    for (const auto& k : all)
      if (!keys.count(k) && !excused.count(k)) missing.push_back(k);
    std::map<std::string, const msg::Alarm*> first;
    std::size_t duplicates = 0;
    for (const auto& a : r.alarms) {
      auto [it, fresh] = first.emplace(a.idempotency_key(), &a);
      if (fresh) continue;
      ++duplicates;
      EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(*it->second, a))
          << r.name << ": key " << a.idempotency_key() << " delivered twice with different content";
    }
    // In order per alarm: RAISED first, update counts rising, CLEARED last.
    std::map<std::string, std::pair<int, std::uint32_t>> last;  // alarm id -> (state rank, update count)
    for (const auto& a : r.alarms) {
      const int rank = a.state() == msg::RAISED ? 0 : a.state() == msg::CLEARED ? 2 : 1;
      auto it = last.find(a.alarm_id());
      if (it != last.end()) {
        const auto [prev_rank, prev_count] = it->second;
        const bool repeat = rank == prev_rank && a.update_count() == prev_count;  // a duplicate
        EXPECT_TRUE(repeat || rank > prev_rank || (rank == 1 && a.update_count() > prev_count))
            << r.name << ": alarm " << a.alarm_id() << " went from state rank " << prev_rank << " (update "
            << prev_count << ") to " << rank << " (update " << a.update_count() << ")";
        if (repeat) continue;
        if (rank < prev_rank) continue;
      }
      last[a.alarm_id()] = {rank, a.update_count()};
    }
    std::printf("fault matrix: %-7s %4zu messages, %4zu keys, %3zu duplicates, %3zu missing of %zu (%zu excused)\n",
                r.name.c_str(), r.alarms.size(), keys.size(), duplicates, missing.size(), all.size(), excused.size());
    EXPECT_TRUE(missing.empty()) << r.name << " never got " << missing.size() << " message(s), the first "
                                 << missing.front();
  }
}

// Waits (up to `timeout`) until every receiver has every key any of them
// or the bus has: delivery after an outage takes the retry ceiling.
std::set<std::string> waitAllDelivered(const Receivers& rx, e2e::Observer& observer, std::chrono::milliseconds timeout) {
  std::set<std::string> all;
  testing::waitUntil(
      [&] {
        const auto got = rx.received();
        all.clear();
        observer.with([&](const e2e::Observed& run) {
          for (const auto& a : run.alarms) all.insert(alarm::idempotencyKey(a.msg));  // the bus's carry none
        });
        for (const auto& r : got)
          for (const auto& k : keysOf(r.alarms)) all.insert(k);
        for (const auto& r : got)
          if (keysOf(r.alarms).size() < all.size()) return false;
        return true;
      },
      timeout, 250ms);
  return all;
}

// The value of a status metric of node `id` (its latest status), or -1.
double metricOf(e2e::Observer& o, const std::string& id, const std::string& name) {
  return o.with([&](const e2e::Observed& run) {
    const auto it = run.status.find(id);
    return it == run.status.end() ? -1.0 : e2e::metric(it->second, name);
  });
}

class FaultMatrix : public ::testing::TestWithParam<Case> {};

TEST_P(FaultMatrix, EveryAlarmReachesEveryReceiver) {
  const Case c = GetParam();
  const bool outage = c.fault == Fault::BrokerDown || c.fault == Fault::WebhookDown;
  const bool disk = c.fault == Fault::OutboxDiskFull;
  if (disk && geteuid() != 0) GTEST_SKIP() << "mounting a tmpfs needs root";
  const double window_s = outage ? 52.0 : 36.0;  // of the scenario (60 s long)
  const std::string dir = ::testing::TempDir() + "/fault-matrix-" + c.name + "-" + std::to_string(getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  Receivers rx(dir);
  ASSERT_TRUE(rx.ok()) << "the broker, subscriber or webhook receiver did not start; " << dir;
  // The outboxes' disk: <data_dir>/outbox (data_dir is the run folder).
  struct Unmount {
    std::string path;
    ~Unmount() {
      if (!path.empty()) umount2(path.c_str(), MNT_DETACH);
    }
  } unmount;
  if (disk) {
    fs::create_directories(dir + "/outbox");
    if (mount("panoptes-test", (dir + "/outbox").c_str(), "tmpfs", 0, "size=4m") != 0)
      GTEST_SKIP() << "cannot mount a tmpfs here (a container without CAP_SYS_ADMIN?)";
    unmount.path = dir + "/outbox";
  }
  const Nanos start = wallNs() + 6 * kNsPerSecond;
  const std::string site = e2e::writeSite(dir, start, rx.sinks());
  ASSERT_FALSE(site.empty()) << "panoptes_site failed; log in " << dir;
  const std::string partition = testing::uniquePartition();
  e2e::Observer observer(partition, false);
  e2e::Pipeline pipeline(dir, site, partition);
  pipeline.startAll();
  std::string why;
  ASSERT_TRUE(e2e::waitReady(observer, 10, 60s, &why)) << "the pipeline did not come up within 60 s (" << why
                                                       << "); logs in " << dir;
  const double up_s = e2e::scenarioSeconds(wallNs(), start);
  const double from_s = std::max(2.0, up_s + 2.0);
  ASSERT_LT(up_s, 12.0) << "the nodes took too long to start (machine overloaded?)";
  auto runUntil = [&](Nanos t, const std::vector<std::string>& down = {}) { return e2e::runUntil(pipeline, t, down); };

  // The fault at scenario 11 s (or 4 s after the pipeline is up, if later):
  // after the first tripwire crossing and with two zone alarms active, so
  // that a killed alarm node has alarms to restore and a killed fusion
  // takes targets with alarms away.
  // The full disk instead from scenario 7 s, over the first crossing and
  // zone entries (7.9-9.3 s): alarms must be raised while it is full.
  const Nanos fault_at = std::max(wallNs() + 4 * kNsPerSecond, start + (disk ? 7 : 11) * kNsPerSecond);
  ASSERT_TRUE(runUntil(fault_at));
  Nanos fault_end = fault_at;
  std::string killed;
  switch (c.fault) {
    case Fault::KillCamera: killed = "camera-cam2"; break;
    case Fault::KillTracker: killed = "tracker-cam3"; break;
    case Fault::KillFusion: killed = "fusion"; break;
    case Fault::KillAlarm: killed = "alarm"; break;
    case Fault::BrokerDown:
      rx.brokerDown();
      fault_end = fault_at + 30 * kNsPerSecond;
      ASSERT_TRUE(runUntil(fault_end));
      ASSERT_TRUE(rx.brokerUp()) << "the broker did not start again";
      break;
    case Fault::WebhookDown:
      rx.webhook().down();
      fault_end = fault_at + 30 * kNsPerSecond;
      ASSERT_TRUE(runUntil(fault_end));
      ASSERT_TRUE(rx.webhook().up()) << "the webhook receiver did not come back on its port";
      break;
    case Fault::OutboxDiskFull: {
      // Fill what is left of it, then free it 10 s later.
      std::ofstream filler(dir + "/outbox/filler", std::ios::binary);
      const std::string block(64 * 1024, 'f');
      while (filler.write(block.data(), static_cast<std::streamsize>(block.size())) && filler.flush()) {
      }
      filler.close();
      fault_end = fault_at + 10 * kNsPerSecond;
      ASSERT_TRUE(runUntil(fault_end));
      fs::remove(dir + "/outbox/filler");
      break;
    }
  }
  if (!killed.empty()) {
    pipeline.kill(killed);
    fault_end = wallNs() + 2 * kNsPerSecond;
    ASSERT_TRUE(runUntil(fault_end, {killed}));
    pipeline.start(killed);
  }
  std::printf("fault matrix %s: pipeline up at scenario %.1f s, fault %.1f-%.1f s\n", c.name, up_s,
              e2e::scenarioSeconds(fault_at, start), e2e::scenarioSeconds(fault_end, start));
  ASSERT_TRUE(runUntil(start + fromSeconds(window_s)));
  const double dropped = disk ? metricOf(observer, "alarm", "sink.mq.dropped") + metricOf(observer, "alarm", "sink.hook.dropped") +
                                    metricOf(observer, "alarm", "sink.jsonl.dropped")
                              : 0;
  // Delivery after an outage: within the retry ceiling (2 s) and a margin.
  const auto drain_t0 = std::chrono::steady_clock::now();
  // (With the disk full some never come: wait less.)
  const std::set<std::string> all = waitAllDelivered(rx, observer, disk ? 8s : 20s);
  const double drain_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - drain_t0).count();
  const auto unclean = pipeline.stopAll();
  EXPECT_TRUE(unclean.empty()) << unclean.front() << " did not stop cleanly; logs in " << dir;
  const auto got = rx.received();
  std::printf("fault matrix %s: %zu alarm messages in all, every receiver caught up %.1f s after the window\n", c.name,
              all.size(), drain_s);

  // While the outboxes' disk was full, new alarms are refused there (logged,
  // counted as dropped): those are excused, the rest must arrive.
  std::set<std::string> excused;
  if (disk) {
    for (const auto& r : got)
      for (const auto& k : all)
        if (!keysOf(r.alarms).count(k)) excused.insert(k);
    std::printf("fault matrix %s: %zu messages missing somewhere, %.0f drops counted by the sinks\n", c.name,
                excused.size(), dropped);
    EXPECT_GE(dropped, static_cast<double>(excused.empty() ? 0 : 1)) << "a loss that no counter shows";
    EXPECT_GT(dropped, 0) << "nothing was refused while the disk was full: the run tested nothing";
    // Every excused message was raised while the disk was full (the alarm's
    // time within the fault, 1 s of margin for the step in flight).
    std::map<std::string, Nanos> time_of;
    for (const auto& r : got)
      for (const auto& a : r.alarms) time_of[a.idempotency_key()] = a.time_ns();
    observer.with([&](const e2e::Observed& run) {
      for (const auto& a : run.alarms) time_of[alarm::idempotencyKey(a.msg)] = a.msg.time_ns();
    });
    for (const auto& k : excused) {
      const Nanos t = time_of[k];
      EXPECT_TRUE(t >= fault_at - kNsPerSecond && t <= fault_end + kNsPerSecond)
          << k << " was lost at " << e2e::scenarioSeconds(t, start) << " s, outside the full disk's "
          << e2e::scenarioSeconds(fault_at, start) << "-" << e2e::scenarioSeconds(fault_end, start) << " s";
    }
  }
  expectDelivered(got, all, excused);

  // Something was at stake: alarms before the fault and after it.
  std::size_t before = 0, after = 0;
  for (const auto& a : got[0].alarms) (a.time_ns() < fault_at ? before : after) += 1;
  EXPECT_GT(before + after, 0u);
  if (outage) {
    std::size_t during = 0;
    for (const auto& a : got[0].alarms) during += a.time_ns() >= fault_at && a.time_ns() < fault_end;
    EXPECT_GT(during, 0u) << "no alarm while the receiver was down: the run tested nothing";
  }

  // And the scenario's events raised their alarms (from the sink's view).
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  ASSERT_TRUE(world) << error;
  std::vector<e2e::Observed::AlarmAt> raised;
  for (const auto& a : got[0].alarms) raised.push_back({a, a.time_ns()});
  const e2e::AlarmMatch m = e2e::matchAlarms(*world, raised, start, window_s, from_s);
  e2e::print((std::string("fault matrix ") + c.name).c_str(), m);
  ASSERT_GT(m.expected, 0);
  if (!disk) {
    EXPECT_GE(m.found, m.expected - 1) << "at most one expected alarm may be missed";
  }
}

const Case kCases[] = {
    {"KillCamera", Fault::KillCamera},   {"KillTracker", Fault::KillTracker}, {"KillFusion", Fault::KillFusion},
    {"KillAlarm", Fault::KillAlarm},     {"BrokerDown", Fault::BrokerDown},   {"WebhookDown", Fault::WebhookDown},
    {"OutboxDiskFull", Fault::OutboxDiskFull},
};
INSTANTIATE_TEST_SUITE_P(Faults, FaultMatrix, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

// 1,000 targets step into a zone at once: the alarm node
// raises 1,000 alarms in one step, and each reaches every receiver once.
TEST(FaultMatrixBurst, AThousandAlarmsInOneSecondReachEveryReceiver) {
  constexpr int kTargets = 1000;
  const std::string dir = ::testing::TempDir() + "/fault-matrix-burst-" + std::to_string(getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  Receivers rx(dir);
  ASSERT_TRUE(rx.ok()) << "the broker, subscriber or webhook receiver did not start; " << dir;
  // A zone far off the standard area, so that no other rule sees them, and
  // targets 2.5 m apart: the engine takes targets born within 1 m of
  // another for fusion's duplicates.
  const std::string site = e2e::writeSite(
      dir, wallNs(),
      rx.sinks() +
          "zones { id: \"burst\" name: \"burst\" points { x: 15 y: 15 } points { x: 125 y: 15 } points { x: 125 y: 85 }"
          " points { x: 15 y: 85 } }\n"
          "rules { id: \"r_burst\" kind: RULE_ZONE_INTRUSION zone: \"burst\" }\n");
  ASSERT_FALSE(site.empty()) << "panoptes_site failed; log in " << dir;
  const std::string partition = testing::uniquePartition();
  e2e::Observer observer(partition, false);
  bus::Publisher<msg::Targets3D> targets(observer.participant(), bus::Topic::Targets3D);
  bus::Publisher<msg::NodeStatus> status(observer.participant(), bus::Topic::Status);
  testing::Process alarm({e2e::bin("alarm_node"), "--config", site, "--dds", "fastdds", "--domain",
                          std::to_string(testing::testDomain()), "--partition", partition},
                         {}, dir + "/alarm.log");
  ASSERT_TRUE(testing::waitUntil([&] { return targets.matchedReaders() >= 2 && status.matchedReaders() >= 2; }, 15s))
      << "alarm_node did not match; log in " << dir;
  // Steps at 15 Hz: for 1 s nobody, then the 1,000 in the zone for 4 s,
  // then nobody again (their alarms clear).
  std::uint64_t step = 0;
  auto publish = [&](Nanos t, bool crowd) {
    msg::Targets3D m;
    m.set_time_ns(t);
    m.set_step(++step);
    for (const auto& cam : e2e::cameraIds()) {
      auto* ct = m.add_cameras();
      ct->set_camera_id(cam);
      ct->set_lag_ms(40);
      ct->set_used(true);
    }
    for (int i = 0; crowd && i < kTargets; ++i) {
        auto* x = m.add_targets();
        x->set_global_id(static_cast<std::uint64_t>(1000 + i));
        x->mutable_position()->set_x(20 + 2.5 * (i % 40));  // a 40 x 25 grid in "burst"
        x->mutable_position()->set_y(20 + 2.5 * (i / 40));
        for (int k = 0; k < 9; ++k) x->add_covariance(k % 4 == 0 ? 0.01 : 0);
        x->add_cameras("cam1");
        x->add_cameras("cam2");
        x->set_state(msg::TARGET_CONFIRMED);
        x->set_first_seen_ns(t - 5 * kNsPerSecond);
      }
    targets.publish(m, "", t);
  };
  const Nanos t0 = wallNs();
  Nanos last_status = 0;
  while (wallNs() < t0 + 8 * kNsPerSecond && alarm.running()) {
    const Nanos now = wallNs();
    if (now - last_status >= kNsPerSecond) {
      for (const auto& cam : e2e::cameraIds()) {
        msg::NodeStatus s;
        s.set_node_id("camera-" + cam);
        s.set_role("camera");
        s.set_camera_id(cam);
        s.set_state(msg::RUNNING);
        s.set_time_ns(now);
        status.publish(s, s.node_id(), now);
      }
      last_status = now;
    }
    publish(now, now >= t0 + kNsPerSecond && now < t0 + 5 * kNsPerSecond);
    std::this_thread::sleep_for(66ms);
  }
  ASSERT_TRUE(alarm.running()) << "alarm_node died; log in " << dir;
  const auto drain_t0 = std::chrono::steady_clock::now();
  const std::set<std::string> all = waitAllDelivered(rx, observer, 60s);
  const double drain_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - drain_t0).count();
  alarm.signal(SIGTERM);
  EXPECT_EQ(alarm.wait(10s), 0);
  const auto got = rx.received();
  // The burst: the RAISED of the zone rule, within one second.
  std::set<std::string> raised;
  Nanos first = 0, last = 0;
  for (const auto& a : got[0].alarms)
    if (a.state() == msg::RAISED && a.rule_id() == "r_burst" && raised.insert(a.alarm_id()).second) {
      first = first ? std::min(first, a.time_ns()) : a.time_ns();
      last = std::max(last, a.time_ns());
    }
  std::printf("fault matrix burst: %zu zone alarms raised within %.3f s, %zu messages in all; every receiver had "
              "all of them %.1f s after the crowd left\n",
              raised.size(), toSeconds(last - first), all.size(), drain_s);
  EXPECT_EQ(raised.size(), static_cast<std::size_t>(kTargets));
  EXPECT_LE(last - first, kNsPerSecond);
  expectDelivered(got, all);
}

}  // namespace
}  // namespace panoptes
