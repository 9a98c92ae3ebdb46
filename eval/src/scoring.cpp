#include "panoptes/eval/scoring.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>
#include "panoptes/common/time.hpp"

namespace panoptes::eval {

namespace {

bool scored(const msg::Target3D& t) {
  return t.state() == msg::TARGET_CONFIRMED || t.state() == msg::TARGET_COASTING;
}

}  // namespace

Accuracy scoreTargets(const sim::World& world, std::int64_t start_ns, const std::vector<msg::Targets3D>& steps,
                      const AccuracyOptions& options) {
  Accuracy a;
  const config::Site& site = world.site();
  double se = 0;
  std::map<std::uint32_t, std::uint64_t> last_match;  // walker -> target it was last matched to
  std::set<std::uint32_t> seen, present;
  for (const auto& m : steps) {
    const double t = toSeconds(m.time_ns() - start_ns);
    const int frame = static_cast<int>(std::lround(t * world.fps()));
    if (t < options.warmup_s || t >= options.until_s || frame < 0 || frame >= world.frameCount()) continue;
    ++a.steps;
    std::vector<sim::WalkerState> truth;
    for (const auto& w : world.walkers(frame))
      if (w.present) truth.push_back(w);
    std::vector<const msg::Target3D*> targets;
    for (const auto& x : m.targets())
      if (scored(x)) targets.push_back(&x);
    // Nearest pairs first, one-to-one.
    std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
    for (std::size_t i = 0; i < targets.size(); ++i)
      for (std::size_t j = 0; j < truth.size(); ++j) {
        const double d = std::hypot(targets[i]->position().x() - truth[j].position.x,
                                    targets[i]->position().y() - truth[j].position.y);
        if (d < options.match_m) pairs.emplace_back(d, i, j);
      }
    std::sort(pairs.begin(), pairs.end());
    std::vector<bool> t_used(targets.size(), false), w_used(truth.size(), false);
    long matched = 0;
    for (const auto& [d, i, j] : pairs) {
      if (t_used[i] || w_used[j]) continue;
      t_used[i] = w_used[j] = true;
      ++matched;
      se += d * d;
      const std::uint32_t wid = truth[j].id;
      const std::uint64_t gid = targets[i]->global_id();
      auto it = last_match.find(wid);
      if (it != last_match.end() && it->second != gid) ++a.id_switches;
      last_match[wid] = gid;
      seen.insert(wid);
    }
    for (const auto& w : truth) present.insert(w.id);
    a.truth += static_cast<long>(truth.size());
    a.matched += matched;
    // The ground truth covers the site's area only (a walker outside it,
    // coming in or gone out, is not "present"), so a target outside it
    // that matched nobody is no false positive: it may be that walker,
    // still in a camera's view. bench_fusion_eval counts the same way.
    for (std::size_t i = 0; i < targets.size(); ++i)
      if (!t_used[i] && sim::insideArea(site, targets[i]->position().x(), targets[i]->position().y())) ++a.false_positives;
  }
  a.rmse_m = a.matched ? std::sqrt(se / static_cast<double>(a.matched)) : 0;
  a.recall = a.truth ? static_cast<double>(a.matched) / static_cast<double>(a.truth) : 0;
  a.precision = a.matched + a.false_positives
                    ? static_cast<double>(a.matched) / static_cast<double>(a.matched + a.false_positives)
                    : 0;
  a.moda = a.truth ? 1.0 - static_cast<double>((a.truth - a.matched) + a.false_positives) / static_cast<double>(a.truth)
                   : 0;
  a.walkers_seen = static_cast<int>(seen.size());
  a.walkers_present = static_cast<int>(present.size());
  return a;
}

EventReport matchEvents(const std::vector<sim::ExpectedEvent>& events, const std::vector<msg::Alarm>& alarms,
                        std::int64_t start_ns, double run_s, const EventOptions& options) {
  EventReport r;
  std::vector<sim::ExpectedEvent> wanted;
  for (const auto& e : events)
    if (!e.rule_id.empty() && e.kind != "zone_exit" && e.time_s + options.late_s <= run_s) wanted.push_back(e);
  std::sort(wanted.begin(), wanted.end(),
            [](const sim::ExpectedEvent& a, const sim::ExpectedEvent& b) { return a.time_s < b.time_s; });
  std::vector<bool> used(alarms.size(), false);
  for (const auto& e : wanted) {
    EventResult res;
    res.event = e;
    double best = 1e300;
    for (std::size_t i = 0; i < alarms.size(); ++i) {
      const auto& a = alarms[i];
      if (used[i] || a.state() != msg::RAISED || a.rule_id() != e.rule_id) continue;
      const double at = toSeconds(a.time_ns() - start_ns);
      if (at < e.time_s - options.early_s || at > e.time_s + options.late_s) continue;
      if (at < best) {
        best = at;
        res.alarm = static_cast<int>(i);
      }
    }
    if (res.alarm >= 0) {
      used[static_cast<std::size_t>(res.alarm)] = true;
      res.delay_s = best - e.time_s;
      ++r.matched;
    } else {
      ++r.missed;
    }
    r.expected.push_back(res);
  }
  for (std::size_t i = 0; i < alarms.size(); ++i)
    if (!used[i] && alarms[i].state() == msg::RAISED) r.extra.push_back(static_cast<int>(i));
  return r;
}

}  // namespace panoptes::eval
