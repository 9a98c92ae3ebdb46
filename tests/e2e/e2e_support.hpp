#pragma once
// Shared by the end-to-end tests (pipeline_test, fault_test): the standard
// synthetic scenario's site, the ten node processes (cameras on Cyclone DDS,
// the rest on Fast DDS), an observer on the bus, and the checks against the
// simulator's ground truth (3-D accuracy, expected alarms).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"
#include "panoptes/eval/events.hpp"
#include "panoptes/eval/targets.hpp"
#include "support/bus_fixture.hpp"
#include "support/process.hpp"

namespace panoptes::e2e {

inline std::string bin(const std::string& name) { return std::string(BIN_DIR) + "/" + name; }

inline const std::vector<std::string>& cameraIds() {
  static const std::vector<std::string> ids = {"cam1", "cam2", "cam3", "cam4"};
  return ids;
}

// The site file of the standard scenario rendered live, frame 0 captured at
// `start` on every camera; `extra_text` (text format) is appended to it
// (more rules, say). Alarms also go to `dir`/alarms.jsonl.
inline std::string writeSite(const std::string& dir, Nanos start, const std::string& extra_text = "") {
  const std::string site = dir + "/site.pbtxt";
  testing::Process p({bin("panoptes_site"), "--standard", "--out", site, "--start-ns", std::to_string(start),
                      "--sink-jsonl", dir + "/alarms.jsonl"},
                     {}, dir + "/site.log");
  const auto code = p.wait(std::chrono::seconds(30));
  if (code != 0) return {};
  if (!extra_text.empty()) std::ofstream(site, std::ios::app) << "\n" << extra_text << "\n";
  return site;
}

// What the observer saw, with wall-clock receive times.
struct Observed {
  struct TargetsAt {
    msg::Targets3D msg;
    Nanos receive_ns = 0;
  };
  struct AlarmAt {
    msg::Alarm msg;
    Nanos receive_ns = 0;
  };
  struct TracksAt {  // a Tracks2D, summarised
    std::string camera_id;
    Nanos receive_ns = 0;
    Nanos capture_ns = 0;
    std::uint64_t seq = 0;
    int confirmed = 0;
  };
  std::vector<TargetsAt> targets;
  std::vector<AlarmAt> alarms;
  std::vector<msg::NodeStatus> statuses;         // every status, in arrival order
  std::map<std::string, msg::NodeStatus> status;  // latest non-STOPPING per node id
  std::vector<TracksAt> tracks;
};

// A participant on the bus (Cyclone DDS, as the cameras) listening to
// targets, alarms and status, and to tracks when asked.
class Observer {
 public:
  Observer(const std::string& partition, bool with_tracks)
      : Observer(testing::openParticipant(bus::Vendor::CycloneDds, partition), with_tracks) {}
  // On a participant of the test's own (a secured one, say).
  Observer(std::unique_ptr<bus::Participant> participant, bool with_tracks) : participant_(std::move(participant)) {
    targets_ = std::make_unique<bus::Subscriber<msg::Targets3D>>(
        *participant_, bus::Topic::Targets3D, [this](bus::Sample<msg::Targets3D>&& s) {
          std::lock_guard lock(mutex_);
          seen_.targets.push_back({std::move(s.msg), s.info.receive_ns});
        });
    alarms_ = std::make_unique<bus::Subscriber<msg::Alarm>>(*participant_, bus::Topic::Alarms,
                                                            [this](bus::Sample<msg::Alarm>&& s) {
                                                              std::lock_guard lock(mutex_);
                                                              seen_.alarms.push_back({std::move(s.msg), s.info.receive_ns});
                                                            });
    status_ = std::make_unique<bus::Subscriber<msg::NodeStatus>>(
        *participant_, bus::Topic::Status, [this](bus::Sample<msg::NodeStatus>&& s) {
          std::lock_guard lock(mutex_);
          seen_.statuses.push_back(s.msg);
          if (s.msg.state() != msg::STOPPING) seen_.status[s.msg.node_id()] = std::move(s.msg);
        });
    if (with_tracks)
      tracks_ = std::make_unique<bus::Subscriber<msg::Tracks2D>>(
          *participant_, bus::Topic::Tracks2D, [this](bus::Sample<msg::Tracks2D>&& s) {
            int confirmed = 0;
            for (const auto& t : s.msg.tracks()) confirmed += t.state() == msg::CONFIRMED ? 1 : 0;
            std::lock_guard lock(mutex_);
            seen_.tracks.push_back({s.msg.camera_id(), s.info.receive_ns, s.msg.capture_time_ns(), s.info.seq, confirmed});
          });
  }
  ~Observer() {
    tracks_.reset();
    status_.reset();
    alarms_.reset();
    targets_.reset();
  }

  bus::Participant& participant() { return *participant_; }
  // Runs `f(const Observed&)` under the lock.
  template <class F>
  auto with(F&& f) {
    std::lock_guard lock(mutex_);
    return f(static_cast<const Observed&>(seen_));
  }
  // A copy of everything so far.
  Observed snapshot() {
    std::lock_guard lock(mutex_);
    return seen_;
  }
  bus::SubscriberStats alarmStats() const { return alarms_->stats(); }
  bus::SubscriberStats statusStats() const { return status_->stats(); }
  bus::SubscriberStats targetStats() const { return targets_->stats(); }

 private:
  std::unique_ptr<bus::Participant> participant_;
  std::mutex mutex_;
  Observed seen_;
  std::unique_ptr<bus::Subscriber<msg::Targets3D>> targets_;
  std::unique_ptr<bus::Subscriber<msg::Alarm>> alarms_;
  std::unique_ptr<bus::Subscriber<msg::NodeStatus>> status_;
  std::unique_ptr<bus::Subscriber<msg::Tracks2D>> tracks_;
};

// Waits (up to `timeout`) until the whole pipeline is up: `nodes` nodes report
// RUNNING (or DEGRADED) on the status topic and every camera was used by
// one of the last 15 Targets3D steps (a second). On a loaded machine
// processes may take seconds to start; faults are timed from this moment,
// not from the scenario's start. `why` says what was missing.
inline bool waitReady(Observer& o, std::size_t nodes, std::chrono::milliseconds timeout, std::string* why = nullptr) {
  return testing::waitUntil(
      [&] {
        return o.with([&](const Observed& run) {
          std::size_t up = 0;
          std::string ids;
          // DEGRADED counts as up: a tracker on a loaded machine may be dropping frames.
          for (const auto& [id, s] : run.status)
            if (s.state() == msg::RUNNING || s.state() == msg::DEGRADED) {
              ++up;
              ids += (ids.empty() ? "" : " ") + id;
            }
          std::set<std::string> used;
          for (std::size_t i = run.targets.size() > 15 ? run.targets.size() - 15 : 0; i < run.targets.size(); ++i)
            for (const auto& c : run.targets[i].msg.cameras())
              if (c.used()) used.insert(c.camera_id());
          if (why)
            *why = std::to_string(up) + " node(s) up (" + ids + "), " + std::to_string(run.targets.size()) +
                   " Targets3D, " + std::to_string(used.size()) + " camera(s) used in the last 15";
          return up >= nodes && used.size() == cameraIds().size();
        });
      },
      timeout);
}

// The ten node processes of the standard pipeline, by node id ("fusion",
// "alarm", "tracker-cam1", "camera-cam1", ...): fusion, alarm and trackers
// on Fast DDS, cameras on Cyclone DDS, each logging to `dir`/<id>.log (a
// restarted node to <id>.<n>.log).
class Pipeline {
 public:
  Pipeline(std::string dir, std::string site, std::string partition)
      : dir_(std::move(dir)), site_(std::move(site)), partition_(std::move(partition)) {}
  ~Pipeline() = default;  // Process kills what is still running

  // Nodes of `role` ("camera", "tracker", ...) join `partition` instead of
  // the pipeline's (set before start).
  void partitionOf(const std::string& role, std::string partition) { role_partition_[role] = std::move(partition); }
  // Nodes of `role` speak `vendor` ("fastdds", "cyclonedds") instead of
  // their default (set before start).
  void vendorOf(const std::string& role, std::string vendor) { role_vendor_[role] = std::move(vendor); }

  void startAll() {
    start("fusion");
    start("alarm");
    for (const auto& cam : cameraIds()) {
      start("tracker-" + cam);
      start("camera-" + cam);
    }
  }
  // Starts (or starts again) one node.
  void start(const std::string& id) {
    const auto dash = id.find('-');
    const std::string role = id.substr(0, dash);
    const std::string exe = role + "_node";
    const auto vendor = role_vendor_.find(role);
    const std::string dds = vendor != role_vendor_.end() ? vendor->second : role == "camera" ? "cyclonedds" : "fastdds";
    const auto own = role_partition_.find(role);
    std::vector<std::string> argv = {bin(exe), "--config", site_, "--dds", dds, "--domain",
                                     std::to_string(testing::testDomain()), "--partition",
                                     own == role_partition_.end() ? partition_ : own->second};
    if (dash != std::string::npos) {
      argv.push_back("--camera");
      argv.push_back(id.substr(dash + 1));
    }
    const int n = starts_[id]++;
    const std::string log = dir_ + "/" + id + (n ? "." + std::to_string(n) : "") + ".log";
    procs_[id] = std::make_unique<testing::Process>(argv, std::vector<std::string>{}, log);
  }
  testing::Process& operator[](const std::string& id) { return *procs_.at(id); }
  // SIGKILL and reap: the node dies without a word, as on a crash.
  void kill(const std::string& id) {
    auto& p = *procs_.at(id);
    p.signal(SIGKILL);
    p.wait(std::chrono::seconds(5));
  }
  // Ids of nodes that are not running (`except` is expected to be down).
  std::vector<std::string> dead(const std::vector<std::string>& except = {}) {
    std::vector<std::string> out;
    for (auto& [id, p] : procs_)
      if (std::find(except.begin(), except.end(), id) == except.end() && !p->running()) out.push_back(id);
    return out;
  }
  // SIGTERM to every running node; ids of those that did not exit 0 within
  // `timeout`, each with its exit code ("alarm (exit 139)") or "(still running)".
  std::vector<std::string> stopAll(std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    std::vector<std::string> live;
    for (auto& [id, p] : procs_)
      if (p->running()) {
        p->signal(SIGTERM);
        live.push_back(id);
      }
    std::vector<std::string> bad;
    for (const auto& id : live)
      if (const auto code = procs_.at(id)->wait(timeout); code != 0)
        bad.push_back(id + (code ? " (exit " + std::to_string(*code) + ")" : " (still running)"));
    return bad;
  }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_, site_, partition_;
  std::map<std::string, std::unique_ptr<testing::Process>> procs_;
  std::map<std::string, int> starts_;
  std::map<std::string, std::string> role_partition_;
  std::map<std::string, std::string> role_vendor_;
};

// Scenario seconds of a capture time.
inline double scenarioSeconds(Nanos t, Nanos start) { return toSeconds(t - start); }

// Sleeps until wall time `t`, checking every 100 ms that every node but
// `down` is running; false (and a test failure) if one died.
inline bool runUntil(Pipeline& p, Nanos t, const std::vector<std::string>& down = {}) {
  while (wallNs() < t) {
    std::this_thread::sleep_for(std::chrono::milliseconds(std::clamp<Nanos>((t - wallNs()) / kNsPerMs, 1, 100)));
    const auto dead = p.dead(down);
    if (!dead.empty()) {
      ADD_FAILURE() << dead.front() << " died; logs in " << p.dir();
      return false;
    }
  }
  return true;
}

// The walkers inside the area at scenario time `t_s` (nearest frame).
inline std::vector<sim::WalkerState> walkersAt(const sim::World& world, double t_s) {
  const int frame = static_cast<int>(std::lround(t_s * world.fps()));
  std::vector<sim::WalkerState> out;
  if (frame < 0 || frame >= world.frameCount()) return out;
  for (const auto& w : world.walkers(frame))
    if (w.present) out.push_back(w);
  return out;
}

// The reported targets of a step matched to the walkers present (the
// project's one 3-D matching, eval::matchToWalkers): walker id -> index of
// its target in `m.targets()`.
inline std::map<std::uint32_t, int> matchWalkers(const msg::Targets3D& m, const std::vector<sim::WalkerState>& truth,
                                                 double gate_m) {
  std::vector<eval::GroundTarget> targets;
  std::vector<int> index;  // into m.targets()
  for (int i = 0; i < m.targets_size(); ++i) {
    const auto& x = m.targets(i);
    if (!eval::isReported(x)) continue;
    targets.push_back({x.global_id(), x.position().x(), x.position().y()});
    index.push_back(i);
  }
  std::vector<const sim::WalkerState*> walkers;
  for (const auto& w : truth) walkers.push_back(&w);
  const std::vector<int> match = eval::matchToWalkers(walkers, targets, gate_m);
  std::map<std::uint32_t, int> out;
  for (std::size_t r = 0; r < truth.size(); ++r)
    if (match[r] >= 0) out[truth[r].id] = index[static_cast<std::size_t>(match[r])];
  return out;
}

// 3-D accuracy of the steps whose time falls in [from_s, to_s) of the
// scenario, scored as the demo's summary scores it (eval::scoreTargets).
inline eval::Accuracy accuracy(const std::vector<Observed::TargetsAt>& targets, const sim::World& world, Nanos start,
                               double from_s, double to_s) {
  std::vector<msg::Targets3D> steps;
  steps.reserve(targets.size());
  for (const auto& [m, receive_ns] : targets) steps.push_back(m);
  eval::AccuracyOptions options;
  options.warmup_s = from_s;
  options.until_s = to_s;
  return eval::scoreTargets(world, start, steps, options);
}

// The expected events of the scenario in [from_s, window_s - 3 s] that must
// raise an alarm, matched to the RAISED alarms of their rule within
// [-1 s, +3 s] (eval::matchEvents: debounce plus a margin, nearest in place),
// with a line per event and per duplicate for the test's output.
struct AlarmMatch {
  eval::EventReport report;
  int expected = 0, found = 0;
  std::vector<std::string> missed, duplicated, matched;
  std::vector<double> duplicate_times;  // scenario seconds of each duplicate
};
inline AlarmMatch matchAlarms(const sim::World& world, const std::vector<Observed::AlarmAt>& alarms, Nanos start,
                              double window_s, double from_s = 0) {
  std::vector<eval::ReportedAlarm> reported;
  for (const auto& a : alarms) reported.push_back(eval::reportedAlarm(a.msg, start));
  eval::EventOptions options;
  options.from_s = from_s;
  options.until_s = window_s;
  AlarmMatch r;
  r.report = eval::matchEvents(eval::expectedAlarms(world, false), reported, &world, options);
  r.expected = static_cast<int>(r.report.expected.size());
  r.found = r.report.matched;
  for (const auto& e : r.report.expected) {
    char line[160];
    std::snprintf(line, sizeof line, "%s %s walker %u at %.2f s", e.event.kind.c_str(), e.event.rule_id.c_str(),
                  e.event.walker_id, e.event.time_s);
    (e.alarm >= 0 ? r.matched : r.missed).push_back(line);
  }
  for (int i : r.report.duplicates) {
    const auto& a = reported[static_cast<std::size_t>(i)];
    r.duplicate_times.push_back(a.time_s);
    r.duplicated.push_back(a.rule_id + " again at " + std::to_string(a.time_s) + " s (alarm " + a.alarm_id + ")");
  }
  return r;
}

inline void print(const char* what, const eval::Accuracy& a) {
  std::printf("%s: %ld steps, RMSE %.3f m, recall %.3f, MODA %.3f, false positives %ld, id switches %ld\n", what,
              a.steps, a.rmse_m, a.recall, a.moda, a.false_positives, a.id_switches);
}

inline void print(const char* what, const AlarmMatch& m) {
  std::printf("%s: %d of %d expected events raised their alarm; %zu duplicate(s), %zu other alarm(s)\n", what, m.found,
              m.expected, m.report.duplicates.size(), m.report.false_alarms.size());
  for (const auto& s : m.matched) std::printf("  raised: %s\n", s.c_str());
  for (const auto& s : m.missed) std::printf("  missed: %s\n", s.c_str());
  for (const auto& s : m.duplicated) std::printf("  duplicate: %s\n", s.c_str());
}

// The counters of `topic` in a status ("sub" or "pub"), or nullptr.
inline const msg::TopicCounters* counters(const msg::NodeStatus& s, const std::string& topic, const std::string& dir) {
  for (const auto& c : s.topics())
    if (c.topic() == topic && c.direction() == dir) return &c;
  return nullptr;
}

inline double metric(const msg::NodeStatus& s, const std::string& name, double fallback = -1) {
  const auto it = s.metrics().find(name);
  return it == s.metrics().end() ? fallback : it->second;
}

// The standard scenario's end checks, as every e2e run of it makes them:
// the 3-D accuracy of [from_s, window_s + 1) and the expected alarms of the
// window. Measured on a loaded 2-core machine (CI and a run beside a
// build): RMSE 0.12-0.14 m, recall 0.99, MODA 0.91-0.99. The thresholds
// leave room for load; they catch a broken stage (no targets, wrong
// calibration, vendors not talking, a flood of false targets). At most one
// expected alarm may be missed (tracker output is not ground truth).
inline AlarmMatch expectStandardRun(const char* label, const Observed& run, const sim::World& world, Nanos start,
                                    double from_s, double window_s) {
  const eval::Accuracy acc = accuracy(run.targets, world, start, from_s, window_s + 1);
  EXPECT_GT(acc.steps, static_cast<long>((window_s - from_s) * 10)) << "Targets3D steps received: fusion below 10 Hz";
  print((std::string(label) + " 3-D").c_str(), acc);
  EXPECT_LT(acc.rmse_m, 0.25);
  EXPECT_GT(acc.recall, 0.85);
  EXPECT_GT(acc.moda, 0.60);
  AlarmMatch alarms = matchAlarms(world, run.alarms, start, window_s, from_s);
  print((std::string(label) + " alarms").c_str(), alarms);
  EXPECT_GT(alarms.expected, 0);
  EXPECT_GE(alarms.found, alarms.expected - 1) << "at most one expected alarm may be missed";
  return alarms;
}

}  // namespace panoptes::e2e
