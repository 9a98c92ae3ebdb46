// eval::TargetScorer and matchToWalkers on the standard scenario's walkers:
// targets placed from the ground truth, so the expected score is known.
#include <cmath>
#include <map>
#include <vector>

#include <gtest/gtest.h>

#include "panoptes/common/time.hpp"
#include "panoptes/eval/targets.hpp"
#include "standard_world.hpp"

namespace panoptes::eval {
namespace {

std::vector<GroundTarget> truthAsTargets(int frame, double dx = 0, std::uint64_t id_offset = 0) {
  std::vector<GroundTarget> out;
  for (const auto& w : world().walkers(frame))
    if (w.present) out.push_back({w.id + id_offset, w.position.x + dx, w.position.y});
  return out;
}

// A frame with at least two walkers inside the area.
int busyFrame() {
  for (int f = 0; f < world().frameCount(); ++f)
    if (truthAsTargets(f).size() >= 2) return f;
  return -1;
}

TEST(EvalTargets, PerfectTargetsScoreOne) {
  TargetScorer scorer(world());
  for (int f = 0; f < 300; ++f) scorer.add(f, truthAsTargets(f, 0.1));
  const Accuracy a = scorer.result();
  ASSERT_GT(a.truth, 0);
  EXPECT_EQ(a.matched, a.truth);
  EXPECT_EQ(a.false_positives, 0);
  EXPECT_EQ(a.id_switches, 0);
  EXPECT_DOUBLE_EQ(a.moda, 1.0);
  EXPECT_NEAR(a.rmse_m, 0.1, 1e-9);
  EXPECT_NEAR(a.modp, 0.8, 1e-9);  // 1 - 0.1 / 0.5
  EXPECT_DOUBLE_EQ(a.kept_one_id, 1.0);
  EXPECT_EQ(a.walkers_seen, a.walkers_present);
}

TEST(EvalTargets, FarTargetsAreMissesAndFalsePositivesInsideTheAreaOnly) {
  const int f = busyFrame();
  ASSERT_GE(f, 0);
  TargetScorer scorer(world());
  std::vector<GroundTarget> targets = truthAsTargets(f, 0.6);  // beyond 0.5 m: no match
  targets.push_back({999, -100, -100});                          // far outside the area: not counted
  scorer.add(f, targets);
  const Accuracy a = scorer.result();
  EXPECT_EQ(a.matched, 0);
  EXPECT_EQ(a.truth, static_cast<long>(targets.size() - 1));
  long inside = 0;
  for (std::size_t i = 0; i + 1 < targets.size(); ++i) inside += sim::insideArea(world().site(), targets[i].x, targets[i].y);
  EXPECT_EQ(a.false_positives, inside);
  EXPECT_LT(a.moda, 0.0 + 1e-12);
}

TEST(EvalTargets, AnIdChangeIsOneSwitch) {
  TargetScorer scorer(world());
  scorer.add(10, truthAsTargets(10));
  scorer.add(11, truthAsTargets(11, 0, 1000));
  scorer.add(12, truthAsTargets(12, 0, 1000));
  const Accuracy a = scorer.result();
  EXPECT_EQ(a.id_switches, static_cast<long>(truthAsTargets(11).size()));
}

TEST(EvalTargets, MatchingIsOneToOneAndMinimisesTheTotalDistance) {
  // Walkers A at x = 0 and B at 0.6 m; target 1 at 0.4 m (A 0.4, B 0.2),
  // target 2 at 1.0 m (B 0.4, A out of reach). Nearest pairs first would
  // take B - target 1 and leave A and target 2 unmatched; the minimum total
  // distance matches both.
  sim::WalkerState a, b;
  a.id = 1;
  a.position = {0, 0, 0};
  b.id = 2;
  b.position = {0.6, 0, 0};
  const std::vector<const sim::WalkerState*> walkers = {&a, &b};
  const std::vector<GroundTarget> targets = {{1, 0.4, 0}, {2, 1.0, 0}};
  const std::vector<int> m = matchToWalkers(walkers, targets, 0.5);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], 0);  // A - target 1
  EXPECT_EQ(m[1], 1);
}

TEST(EvalTargets, AContinuingMatchWithinReachIsKeptOverANearerOne) {
  // Two walkers side by side, 0.3 m apart, and two targets between them
  // whose nearer walker swaps from one step to the next: each target stays
  // within 0.5 m of its own walker, so CLEAR MOT keeps the pairs and counts
  // no switch (nearest pairs each step would count four).
  sim::WalkerState a, b;
  a.id = 1;
  b.id = 2;
  const std::vector<const sim::WalkerState*> walkers = {&a, &b};
  std::map<std::uint32_t, std::uint64_t> previous;
  a.position = {0, 0, 0};
  b.position = {0.3, 0, 0};
  std::vector<int> m = matchToWalkers(walkers, {{10, 0.05, 0}, {20, 0.25, 0}}, 0.5, nullptr, &previous);
  ASSERT_EQ(m, (std::vector<int>{0, 1}));
  previous = {{1, 10}, {2, 20}};
  // Now target 10 is nearer to B and target 20 nearer to A.
  m = matchToWalkers(walkers, {{10, 0.2, 0}, {20, 0.1, 0}}, 0.5, nullptr, &previous);
  EXPECT_EQ(m, (std::vector<int>{0, 1}));
  // Without the previous step the nearer pairs win.
  m = matchToWalkers(walkers, {{10, 0.2, 0}, {20, 0.1, 0}}, 0.5);
  EXPECT_EQ(m, (std::vector<int>{1, 0}));
  // Beyond reach a continuing pair is not kept.
  m = matchToWalkers(walkers, {{10, 0.9, 0}, {20, 0.1, 0}}, 0.5, nullptr, &previous);
  EXPECT_EQ(m, (std::vector<int>{-1, 1}));
}

TEST(EvalTargets, RecordedStepsAreScoredAtTheirFrame) {
  const std::int64_t start = world().startTimeNs();
  std::vector<msg::Targets3D> steps;
  for (int f = 0; f < 150; ++f) {
    msg::Targets3D m;
    m.set_time_ns(frameTimeNs(start, f, world().fps()));
    for (const auto& g : truthAsTargets(f)) {
      auto* t = m.add_targets();
      t->set_global_id(g.global_id);
      t->mutable_position()->set_x(g.x);
      t->mutable_position()->set_y(g.y);
      t->set_state(msg::TARGET_CONFIRMED);
    }
    auto* tentative = m.add_targets();  // not reported, not scored
    tentative->set_state(msg::TARGET_TENTATIVE);
    tentative->mutable_position()->set_x(5);
    tentative->mutable_position()->set_y(4);
    steps.push_back(m);
  }
  const Accuracy a = scoreTargets(world(), start, steps, {.warmup_s = 2.0});
  EXPECT_EQ(a.steps, 150 - 30);
  EXPECT_DOUBLE_EQ(a.moda, 1.0);
}

}  // namespace
}  // namespace panoptes::eval
