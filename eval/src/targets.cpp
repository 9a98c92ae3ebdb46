#include "panoptes/eval/targets.hpp"

#include <algorithm>
#include <cmath>

#include "panoptes/common/time.hpp"

namespace panoptes::eval {

double WalkerAccuracy::keptOneId() const {
  int most = 0;
  for (const auto& [id, n] : ids) most = std::max(most, n);
  return matched > 0 ? static_cast<double>(most) / matched : 0.0;
}

std::vector<int> matchToWalkers(const std::vector<const sim::WalkerState*>& walkers,
                                const std::vector<GroundTarget>& targets, double match_m, AssignmentScratch* scratch,
                                const std::map<std::uint32_t, std::uint64_t>* previous) {
  AssignmentScratch local;
  if (scratch == nullptr) scratch = &local;
  const int rows = static_cast<int>(walkers.size()), cols = static_cast<int>(targets.size());
  std::vector<double> costs(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols), kInfeasible);
  for (int r = 0; r < rows; ++r) {
    const sim::WalkerState& w = *walkers[static_cast<std::size_t>(r)];
    const std::uint64_t* before = nullptr;
    if (previous) {
      const auto it = previous->find(w.id);
      if (it != previous->end()) before = &it->second;
    }
    for (int k = 0; k < cols; ++k) {
      const auto& t = targets[static_cast<std::size_t>(k)];
      const double d = std::hypot(w.position.x - t.x, w.position.y - t.y);
      if (d > match_m) continue;
      // Continuing pairs first (at most one per walker and per target, so
      // any set of them beats any set with fewer), then by distance.
      costs[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(k)] =
          d - (before && *before == t.global_id ? 1000.0 : 0.0);
    }
  }
  std::vector<int> assignment;
  solveAssignment(costs, rows, cols, scratch, &assignment);
  return assignment;
}

TargetScorer::TargetScorer(const sim::World& world, AccuracyOptions options) : world_(&world), options_(options) {}

void TargetScorer::add(int frame, const std::vector<GroundTarget>& targets, Trace* trace) {
  const double t = frame / world_->fps();
  if (frame < 0 || frame >= world_->frameCount() || t < options_.warmup_s || t >= options_.until_s) return;
  ++acc_.steps;
  const std::vector<sim::WalkerState> all = world_->walkers(frame);
  std::vector<const sim::WalkerState*> walkers;
  for (const auto& w : all)
    if (w.active) walkers.push_back(&w);
  const std::vector<int> match = matchToWalkers(walkers, targets, options_.match_m, &scratch_, &previous_step_);
  previous_step_.clear();
  std::vector<char> used(targets.size(), 0);
  for (std::size_t r = 0; r < walkers.size(); ++r) {
    const int k = match[r];
    if (k >= 0) used[static_cast<std::size_t>(k)] = 1;
    const sim::WalkerState& w = *walkers[r];
    if (!w.present) continue;
    ++acc_.truth;
    WalkerAccuracy& wa = acc_.walkers[w.id];
    ++wa.truth_steps;
    if (k < 0) {
      if (trace) trace->misses.push_back(w.id);
      continue;
    }
    const GroundTarget& g = targets[static_cast<std::size_t>(k)];
    const double d = std::hypot(w.position.x - g.x, w.position.y - g.y);
    ++acc_.matched;
    ++wa.matched;
    squared_sum_ += d * d;
    modp_sum_ += 1 - d / options_.match_m;
    ++wa.ids[g.global_id];
    auto last = last_id_.find(w.id);
    if (last != last_id_.end() && last->second != g.global_id) {
      ++wa.id_switches;
      if (trace) trace->switches.emplace_back(w.id, last->second, g.global_id);
    }
    last_id_[w.id] = g.global_id;
    previous_step_[w.id] = g.global_id;
  }
  const config::Site& site = world_->site();
  for (std::size_t k = 0; k < targets.size(); ++k) {
    if (used[k] || !sim::insideArea(site, targets[k].x, targets[k].y)) continue;
    ++acc_.false_positives;
    if (trace) trace->false_targets.push_back(targets[k]);
  }
}

Accuracy TargetScorer::result() const {
  Accuracy a = acc_;
  const auto n = static_cast<double>(a.matched);
  a.rmse_m = a.matched ? std::sqrt(squared_sum_ / n) : 0;
  a.modp = a.matched ? modp_sum_ / n : 0;
  a.recall = a.truth ? n / static_cast<double>(a.truth) : 0;
  a.precision = a.matched + a.false_positives ? n / static_cast<double>(a.matched + a.false_positives) : 0;
  a.moda = a.truth ? 1.0 - static_cast<double>((a.truth - a.matched) + a.false_positives) / static_cast<double>(a.truth)
                   : 0;
  double kept = 0;
  for (const auto& [id, w] : a.walkers) {
    a.id_switches += w.id_switches;
    if (w.matched == 0) continue;
    ++a.walkers_seen;
    kept += w.keptOneId();
  }
  a.walkers_present = static_cast<int>(a.walkers.size());
  a.kept_one_id = a.walkers_seen ? kept / a.walkers_seen : 0;
  return a;
}

std::vector<GroundTarget> reportedTargets(const msg::Targets3D& step) {
  std::vector<GroundTarget> out;
  for (const auto& x : step.targets())
    if (isReported(x)) out.push_back({x.global_id(), x.position().x(), x.position().y()});
  return out;
}

Accuracy scoreTargets(const sim::World& world, std::int64_t start_ns, const std::vector<msg::Targets3D>& steps,
                      const AccuracyOptions& options) {
  TargetScorer scorer(world, options);
  for (const auto& m : steps)
    scorer.add(static_cast<int>(std::lround(toSeconds(m.time_ns() - start_ns) * world.fps())), reportedTargets(m));
  return scorer.result();
}

}  // namespace panoptes::eval
