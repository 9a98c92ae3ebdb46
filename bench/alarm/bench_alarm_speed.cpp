// Step time of the alarm core for 200 targets and 50 rules on one core
// (issue 6: target <= 1 ms), beside a baseline measured in the same run:
// the bare cost of 200 x 50 point-in-polygon tests (crossing number over
// the same polygons, no state, no alarms).
//
//   bench_alarm_speed [--seconds 2] [--targets 200] [--rules 50] [--path 8] [--tracked 1] [--max-ratio R]
//                     [--max-ms X]
// --path: evidence path length (EngineOptions::path_length).
// --tracked: 1 (default) the engine options alarm_node uses
// (alarm::kTrackedInput: minimum target age, duplicate radius), 0 the defaults.
// --max-ratio: exit 1 when the median step's CPU time is more than R times
// the baseline's median measured in the same run (what ctest checks: a
// ratio holds on a shared machine where an absolute time does not), or
// when nothing was measured.
// --max-ms: exit 1 when the median step's CPU time is longer (off by
// default: a shared machine's timing is not a test). Step times are given
// as thread CPU time (what the step costs) and as wall time.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "panoptes/alarm/engine.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/alarm/geometry.hpp"

namespace {

using namespace panoptes;
using Clock = std::chrono::steady_clock;

struct Args {
  double seconds = 2.0;
  int targets = 200;
  int rules = 50;
  double max_ms = 0;
  double max_ratio = 0;
  int path = alarm::EngineOptions{}.path_length;
  bool tracked = true;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const double v = std::atof(argv[i + 1]);
    if (k == "--seconds") a.seconds = v;
    else if (k == "--targets") a.targets = static_cast<int>(v);
    else if (k == "--rules") a.rules = static_cast<int>(v);
    else if (k == "--max-ms") a.max_ms = v;
    else if (k == "--max-ratio") a.max_ratio = v;
    else if (k == "--path") a.path = static_cast<int>(v);
    else if (k == "--tracked") a.tracked = v != 0;
    else {
      std::fprintf(stderr, "unknown flag %s\n", argv[i]);
      std::exit(2);
    }
  }
  return a;
}

// A 100 m x 100 m site: one zone (a random hexagon) per rule, tripwires
// across the area; rules of every target kind in a fixed mix.
config::Site makeSite(int rules, std::mt19937& rng) {
  std::uniform_real_distribution<double> centre(10, 90);
  std::uniform_real_distribution<double> radius(3, 10);
  config::Site site;
  for (int i = 0; i < rules; ++i) {
    auto* z = site.add_zones();
    z->set_id("z" + std::to_string(i));
    const double cx = centre(rng);
    const double cy = centre(rng);
    for (int k = 0; k < 6; ++k) {
      const double a = k * M_PI / 3;
      const double r = radius(rng);
      auto* p = z->add_points();
      p->set_x(cx + r * std::cos(a));
      p->set_y(cy + r * std::sin(a));
    }
    auto* w = site.add_tripwires();
    w->set_id("w" + std::to_string(i));
    w->mutable_a()->set_x(cx - 5);
    w->mutable_a()->set_y(cy);
    w->mutable_b()->set_x(cx + 5);
    w->mutable_b()->set_y(cy + 1);
  }
  const config::RuleKind mix[] = {config::RULE_ZONE_INTRUSION, config::RULE_ZONE_INTRUSION,
                                  config::RULE_LOITERING,      config::RULE_TRIPWIRE,
                                  config::RULE_ZONE_INTRUSION, config::RULE_SPEED,
                                  config::RULE_CROWDING,       config::RULE_TRIPWIRE,
                                  config::RULE_LOITERING,      config::RULE_TARGET_LOST};
  for (int i = 0; i < rules; ++i) {
    auto* r = site.add_rules();
    r->set_id("rule" + std::to_string(i));
    r->set_kind(mix[i % 10]);
    r->set_zone("z" + std::to_string(i));
    if (r->kind() == config::RULE_TRIPWIRE) r->set_tripwire("w" + std::to_string(i));
    r->set_dwell_s(5);
  }
  return site;
}

// The baseline: crossing-number point-in-polygon, no bounding box.
bool inside(const std::vector<alarm::Vec2>& poly, double x, double y) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    if ((poly[i].y > y) != (poly[j].y > y) &&
        x < (poly[j].x - poly[i].x) * (y - poly[i].y) / (poly[j].y - poly[i].y) + poly[i].x) {
      in = !in;
    }
  }
  return in;
}

// CPU time of this thread, ms: what the step costs on its core, without
// the time other processes held it (the machine is shared).
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double mean(const std::vector<double>& v) {
  double sum = 0;
  for (const double x : v) sum += x;
  return v.empty() ? 0 : sum / static_cast<double>(v.size());
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  std::mt19937 rng(6);
  const config::Site site = makeSite(args.rules, rng);
  alarm::EngineOptions options = args.tracked ? alarm::kTrackedInput : alarm::EngineOptions{};
  options.path_length = args.path;
  auto made = alarm::Engine::create(site, options);
  if (!made.ok()) {
    std::fprintf(stderr, "%s\n", made.error().str().c_str());
    return 1;
  }
  alarm::Engine& engine = *made;

  // Walkers bouncing in the area at 0.5..4 m/s (some above the 2.5 m/s
  // speed limit), 10 Hz steps.
  std::uniform_real_distribution<double> pos(0, 100);
  std::uniform_real_distribution<double> speed(0.5, 4.0);
  std::uniform_real_distribution<double> heading(0, 2 * M_PI);
  alarm::Targets targets(static_cast<std::size_t>(args.targets));
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const double v = speed(rng);
    const double h = heading(rng);
    targets[i].id = i + 1;
    targets[i].position = {pos(rng), pos(rng), 0};
    targets[i].velocity = {v * std::cos(h), v * std::sin(h), 0};
    targets[i].cameras = {"cam1", "cam2"};
  }
  std::vector<std::vector<alarm::Vec2>> polygons;
  for (const auto& z : site.zones()) {
    std::vector<alarm::Vec2> p;
    for (const auto& q : z.points()) p.push_back({q.x(), q.y()});
    polygons.push_back(std::move(p));
  }

  constexpr double kDt = 0.1;
  std::int64_t t = 1'765'000'000'000'000'000;
  std::vector<double> step_ms;
  std::vector<double> base_ms;
  std::vector<double> step_cpu_ms;
  std::size_t alarms = 0;
  std::size_t most = 0;  // alarm messages of the busiest step
  std::size_t hits = 0;
  const auto stop_at = Clock::now() + std::chrono::duration<double>(args.seconds);
  while (Clock::now() < stop_at) {
    for (auto& g : targets) {
      g.position.x += g.velocity.x * kDt;
      g.position.y += g.velocity.y * kDt;
      if (g.position.x < 0 || g.position.x > 100) g.velocity.x = -g.velocity.x;
      if (g.position.y < 0 || g.position.y > 100) g.velocity.y = -g.velocity.y;
    }
    t += static_cast<std::int64_t>(kDt * 1e9);
    const double c0 = threadCpuMs();
    const auto t0 = Clock::now();
    const std::size_t n = engine.step(targets, t).size();
    alarms += n;
    most = std::max(most, n);
    const auto t1 = Clock::now();
    step_cpu_ms.push_back(threadCpuMs() - c0);
    for (const auto& poly : polygons) {
      for (const auto& g : targets) hits += inside(poly, g.position.x, g.position.y);
    }
    const auto t2 = Clock::now();
    step_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    base_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
  }
  const double p50 = percentile(step_cpu_ms, 50);
  const double p99 = percentile(step_ms, 99);
  const double b50 = percentile(base_ms, 50);  // wall; short enough to be rarely preempted
  std::printf("bench_alarm_speed (engine options %s): %d targets, %zu rules, %zu steps, %zu alarm messages (%.1f per "
              "step, busiest %zu), %zu pip hits\n",
              args.tracked ? "kTrackedInput" : "default", args.targets, engine.ruleCount(), step_ms.size(), alarms,
              static_cast<double>(alarms) / static_cast<double>(std::max<std::size_t>(1, step_ms.size())),
              most, hits);
  std::printf("  step cpu  p50 %.4f ms  mean %.4f ms  p99 %.4f ms  max %.4f ms  (target <= 1 ms)\n",
              p50, mean(step_cpu_ms), percentile(step_cpu_ms, 99), percentile(step_cpu_ms, 100));
  std::printf("  step wall p50 %.4f ms  p99 %.4f ms  max %.4f ms  (includes preemption)\n",
              percentile(step_ms, 50), p99, percentile(step_ms, 100));
  std::printf("  baseline  p50 %.4f ms  (%dx%d point-in-polygon)\n", b50, args.targets, args.rules);
  std::printf("  ratio step/baseline p50 %.2f (wall %.2f)\n", b50 > 0 ? p50 / b50 : 0.0,
              b50 > 0 ? percentile(step_ms, 50) / b50 : 0.0);
  if (args.max_ratio > 0 && !(b50 > 0 && p50 > 0)) {
    std::printf("FAIL: nothing measured (%zu steps)\n", step_cpu_ms.size());
    return 1;
  }
  if (args.max_ratio > 0 && p50 / b50 > args.max_ratio) {
    std::printf("FAIL: median step (cpu) / baseline %.2f > %.2f\n", p50 / b50, args.max_ratio);
    return 1;
  }
  if (args.max_ms > 0 && p50 > args.max_ms) {
    std::printf("FAIL: median step (cpu) %.4f ms > %.4f ms\n", p50, args.max_ms);
    return 1;
  }
  return 0;
}
