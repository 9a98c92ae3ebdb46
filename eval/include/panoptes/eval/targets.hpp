#pragma once
// 3-D targets scored against the synthetic world's walkers: the one scoring
// of the project's 3-D output, used by bench_fusion_eval, bench_alarm_eval,
// the demo's report (and through it bench_e2e) and the end-to-end tests.
// No DDS, no clock.
//
// Per step, the walkers in the scene (inside the site's area or not) are
// matched one-to-one to the scored targets, minimising the summed ground
// distance (Hungarian), pairs further than match_m apart never matched: the
// multi-view pedestrian benchmarks' rule (WILDTRACK, MultiviewX: 0.5 m).
// Only walkers inside the area count as truth (a miss or a hit); a target
// that matched nobody is a false positive only inside the area, since a
// walker just outside it, still in a camera's view, may explain it.

#include <cstdint>
#include <limits>
#include <map>
#include <tuple>
#include <vector>

#include "panoptes/common/assignment.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/targets3d.pb.h"

namespace panoptes::eval {

// One target of a step, as the scorer sees it: its global id and its foot
// point on the ground (metres).
struct GroundTarget {
  std::uint64_t global_id = 0;
  double x = 0, y = 0;
};

struct AccuracyOptions {
  double match_m = 0.5;  // metres on the ground
  // Steps before this many seconds of the scenario are left out: the
  // trackers' background models warm up.
  double warmup_s = 0.0;
  // Steps from this many seconds of the scenario on are left out too (a
  // test scores a window of the run).
  double until_s = std::numeric_limits<double>::infinity();
};

struct WalkerAccuracy {
  int truth_steps = 0;                  // steps it was inside the area
  int matched = 0;                      // of those, matched to a target
  std::map<std::uint64_t, int> ids;     // global id -> matched steps under it
  int id_switches = 0;                  // matched to another id than the last one
  double keptOneId() const;             // share of its matched steps under its most frequent id
};

struct Accuracy {
  long steps = 0;            // steps scored
  long truth = 0;            // walker-steps inside the area
  long matched = 0;          // of those, matched to a target
  long false_positives = 0;  // targets inside the area matched to no walker
  long id_switches = 0;      // summed over walkers
  double rmse_m = 0;         // ground distance of the matches, metres
  double modp = 0;           // mean of 1 - d / match_m over the matches
  double recall = 0;         // matched / truth
  double precision = 0;      // matched / (matched + false positives)
  double moda = 0;           // 1 - (misses + false positives) / truth
  double kept_one_id = 0;    // mean over walkers matched at least once of WalkerAccuracy::keptOneId
  int walkers_seen = 0;      // distinct walkers matched at least once
  int walkers_present = 0;   // distinct walkers inside the area during the scored steps
  std::map<std::uint32_t, WalkerAccuracy> walkers;
};

// The one-to-one matching of one step: for each walker of `walkers` the
// index of its target in `targets`, or -1. Used by the scorer and by anyone
// who maps global ids to walkers (bench_alarm_eval). With `previous` (walker
// id -> global id matched in the step before), a pair that continues is
// kept whenever it is within match_m, before any nearer one (CLEAR MOT's
// rule, as the 2-D evaluator and TrackEval have it): two targets passing
// close to two walkers are not an id switch each time the nearer swaps.
std::vector<int> matchToWalkers(const std::vector<const sim::WalkerState*>& walkers,
                                const std::vector<GroundTarget>& targets, double match_m,
                                AssignmentScratch* scratch = nullptr,
                                const std::map<std::uint32_t, std::uint64_t>* previous = nullptr);

// Scores step by step; result() at any time.
class TargetScorer {
 public:
  TargetScorer(const sim::World& world, AccuracyOptions options = {});
  // The scored targets of the step at scenario frame `frame` (confirmed and
  // coasting ones: what the system reports). Steps outside
  // [warmup_s, until_s) or the scenario are left out. The trace, when
  // given, receives this step's unmatched walkers and targets and the id
  // switches (walker, id before, id now).
  struct Trace {
    std::vector<std::uint32_t> misses;
    std::vector<GroundTarget> false_targets;
    std::vector<std::tuple<std::uint32_t, std::uint64_t, std::uint64_t>> switches;
  };
  void add(int frame, const std::vector<GroundTarget>& targets, Trace* trace = nullptr);
  Accuracy result() const;

 private:
  const sim::World* world_;
  AccuracyOptions options_;
  Accuracy acc_;
  double squared_sum_ = 0, modp_sum_ = 0;
  std::map<std::uint32_t, std::uint64_t> last_id_;
  std::map<std::uint32_t, std::uint64_t> previous_step_;  // walker id -> global id matched in the step before
  AssignmentScratch scratch_;
};

// What the system reports and is scored: confirmed and coasting targets.
inline bool isReported(const msg::Target3D& t) {
  return t.state() == msg::TARGET_CONFIRMED || t.state() == msg::TARGET_COASTING;
}
// The reported targets of a Targets3D.
std::vector<GroundTarget> reportedTargets(const msg::Targets3D& step);
// Recorded steps of a run: each at the scenario frame of its time
// (`start_ns` is the capture time of frame 0).
Accuracy scoreTargets(const sim::World& world, std::int64_t start_ns, const std::vector<msg::Targets3D>& steps,
                      const AccuracyOptions& options = {});

}  // namespace panoptes::eval
