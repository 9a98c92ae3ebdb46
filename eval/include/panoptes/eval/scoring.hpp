#pragma once
// A recorded run of the system scored against the synthetic world's ground
// truth: 3-D accuracy of the published targets and the alarms the
// scenario's events must raise. No DDS, no clock: the inputs are messages as
// recorded (Targets3D, Alarm) and the World that the cameras rendered.
//
// Shared by the demo's report (panoptes_report) and the end-to-end tests.

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "panoptes/alarm.pb.h"
#include "panoptes/sim/world.hpp"
#include "panoptes/targets3d.pb.h"

namespace panoptes::eval {

struct AccuracyOptions {
  // A target within this distance of a walker (ground plane, metres) is a
  // match: the threshold of the multi-view pedestrian benchmarks (WILDTRACK,
  // MultiviewX).
  double match_m = 0.5;
  // Steps before this many seconds of the scenario are left out: the
  // trackers' background models warm up.
  double warmup_s = 2.0;
  // Steps from this many seconds of the scenario on are left out too (a
  // test scores a window of the run).
  double until_s = std::numeric_limits<double>::infinity();
};

struct Accuracy {
  long steps = 0;          // fusion steps scored
  long truth = 0;          // walker-steps inside the area
  long matched = 0;        // target-walker pairs within match_m
  long false_positives = 0;  // targets inside the area matched to no walker
  long id_switches = 0;    // a walker matched to a different target than before
  double rmse_m = 0;       // over the matched pairs, metres
  double recall = 0;       // matched / truth
  double precision = 0;    // matched / (matched + false positives)
  double moda = 0;         // 1 - (misses + false positives) / truth
  int walkers_seen = 0;    // distinct walkers matched at least once
  int walkers_present = 0; // distinct walkers inside the area during the scored steps
};

// Scores every step whose time falls within the scenario: per step, the
// confirmed and coasting targets are matched one-to-one to the walkers
// inside the area, nearest pairs first, within match_m. `start_ns` is the
// capture time of scenario frame 0.
Accuracy scoreTargets(const sim::World& world, std::int64_t start_ns, const std::vector<msg::Targets3D>& steps,
                      const AccuracyOptions& options = {});

struct EventOptions {
  double early_s = 1.0;  // an alarm may come this much before the event (debounce is measured from detection)
  double late_s = 3.0;   // and this much after it (debounce, confirmation and fusion lag)
};

struct EventResult {
  sim::ExpectedEvent event;
  int alarm = -1;        // index into the alarms given, -1: missed
  double delay_s = 0;    // alarm time minus event time
};

struct EventReport {
  std::vector<EventResult> expected;  // the events a rule must report, within the run
  std::vector<int> extra;             // RAISED alarms that match no expected event
  int matched = 0;
  int missed = 0;
};

// The scenario's expected events that name a rule (zone exits are ends of
// alarms, not alarms, and are left out), up to `run_s` seconds of scenario
// minus `late_s`, each matched to one RAISED alarm of that rule within
// [event - early_s, event + late_s], earliest first; an alarm is used once.
EventReport matchEvents(const std::vector<sim::ExpectedEvent>& events, const std::vector<msg::Alarm>& alarms,
                        std::int64_t start_ns, double run_s, const EventOptions& options = {});

}  // namespace panoptes::eval
