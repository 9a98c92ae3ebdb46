// The alarm core on the standard scenario's ground-truth 3-D tracks,
// compared with the simulator's expected events: precision and recall per
// rule, and the delay from each event to its alarm (p50, max).
// Issue 6 target with ground-truth input: precision = recall = 1.0 for
// every rule, delay <= the rule's debounce + one step.
//
//   bench_alarm_eval [--check] [--noise-m S]
//   --check    exit 1 when a target is missed
//   --noise-m  add Gaussian noise of S metres to every position (and S m/s
//              to every velocity), seeded: how the rules cope with jitter
//              like a tracker's (the targets are for S = 0)
//
// Event kinds and the alarm that answers each:
//   zone_enter -> RAISED of the zone_intrusion rule, zone_exit -> its CLEARED,
//   tripwire -> RAISED of the tripwire rule (with the same direction),
//   loitering -> RAISED of the loitering rule, running -> RAISED of the speed rule.
// Events whose rule_id is empty (no rule must fire) are not counted. The
// bench also adds one rule of its own, camera_health on every camera, and
// expects it when a camera's outage (World::inOutage) outlasts timeout_s.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "panoptes/alarm/engine.hpp"
#include "panoptes/sim/world.hpp"

namespace {

using namespace panoptes;

struct Event {
  double time_s = 0;
  std::uint64_t target = 0;  // 0: a camera event
  std::string camera;
  std::string direction;
  bool matched = false;
};

struct Answer {
  double time_s = 0;
  std::uint64_t target = 0;
  std::string camera;
  std::string direction;
  bool matched = false;
};

// One rule and one kind of its alarm (RAISED, or CLEARED for zone exits).
struct Channel {
  std::string rule_id;
  std::string what;          // "zone_enter", "zone_exit", "tripwire", ...
  double budget_s = 0;       // debounce + one step
  std::vector<Event> events;
  std::vector<Answer> answers;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::lround(p / 100.0 * static_cast<double>(v.size() - 1)))];
}

std::string channelOf(const std::string& rule_kind, msg::AlarmState state) {
  if (rule_kind == "zone_intrusion") {
    return state == msg::RAISED ? "zone_enter" : state == msg::CLEARED ? "zone_exit" : "";
  }
  if (state != msg::RAISED) return "";
  if (rule_kind == "speed") return "running";
  return rule_kind;  // tripwire, loitering, camera_health, ...
}

}  // namespace

int main(int argc, char** argv) {
  bool check = false;
  double noise_m = 0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--check") == 0) {
      check = true;
    } else if (std::strcmp(argv[i], "--noise-m") == 0 && i + 1 < argc) {
      noise_m = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: bench_alarm_eval [--check] [--noise-m S]\n");
      return 2;
    }
  }
  std::mt19937 rng(6);
  std::normal_distribution<double> jitter(0.0, 1.0);
  auto noisy = [&](double v) { return noise_m > 0 ? v + noise_m * jitter(rng) : v; };
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  if (!world) {
    std::fprintf(stderr, "standard scenario: %s\n", error.c_str());
    return 1;
  }
  const double fps = world->fps();
  const double step_s = 1.0 / fps;
  config::Site site = world->site();
  // The bench's own camera-health rule (the standard site has none).
  constexpr double kHealthTimeout = 1.0;
  auto* health = site.add_rules();
  health->set_id("bench_camera_health");
  health->set_kind(config::RULE_CAMERA_HEALTH);
  health->set_timeout_s(kHealthTimeout);

  auto made = alarm::Engine::create(site);
  if (!made.ok()) {
    for (const auto& e : made.errors) std::fprintf(stderr, "site: %s\n", e.str().c_str());
    return 1;
  }
  alarm::Engine& engine = *made.engine;

  std::map<std::string, Channel> channels;  // key: rule_id + "/" + what
  auto channel = [&](const std::string& rule_id, const std::string& what) -> Channel& {
    Channel& c = channels[rule_id + "/" + what];
    c.rule_id = rule_id;
    c.what = what;
    for (const auto& r : site.rules()) {
      if (r.id() == rule_id) c.budget_s = (what == "zone_exit" ? r.debounce_s() : r.debounce_s()) + step_s;
    }
    return c;
  };
  for (const auto& e : world->expectedEvents()) {
    if (e.rule_id.empty()) continue;
    channel(e.rule_id, e.kind).events.push_back({e.time_s, e.walker_id, "", e.direction, false});
  }

  // Feed every frame: active walkers as confirmed targets (id = walker id),
  // every camera not in its outage as seen at this frame.
  const std::int64_t t0 = world->startTimeNs();
  const auto& cams = world->cameras();
  std::vector<double> outage_start(cams.size(), -1);
  for (int f = 0; f < world->frameCount(); ++f) {
    const std::int64_t t = t0 + static_cast<std::int64_t>(std::llround(f * 1e9 / fps));
    alarm::Targets targets;
    for (const sim::WalkerState& w : world->walkers(f)) {
      if (!w.active) continue;
      alarm::Target g;
      g.id = w.id;
      g.position = {noisy(w.position.x), noisy(w.position.y), w.position.z};
      g.velocity = {noisy(w.velocity.x), noisy(w.velocity.y), w.velocity.z};
      g.cameras = {"gt"};
      targets.push_back(std::move(g));
    }
    alarm::StepContext ctx;
    for (std::size_t c = 0; c < cams.size(); ++c) {
      if (!world->inOutage(c, f)) {
        ctx.cameras.push_back({cams[c].id, t});
        if (outage_start[c] >= 0) {
          // The outage ended; it is expected as an alarm if it outlasted the timeout.
          const double last_seen = outage_start[c] - step_s;
          if ((f / fps) - last_seen > kHealthTimeout) {
            Event e;
            e.time_s = last_seen + kHealthTimeout;
            e.camera = cams[c].id;
            channel("bench_camera_health", "camera_health").events.push_back(e);
          }
          outage_start[c] = -1;
        }
      } else if (outage_start[c] < 0) {
        outage_start[c] = f / fps;
      }
    }
    for (const msg::Alarm& a : engine.step(targets, t, ctx)) {
      const std::string what = channelOf(a.rule_kind(), a.state());
      if (what.empty()) continue;
      Answer ans;
      ans.time_s = static_cast<double>(a.time_ns() - t0) * 1e-9;
      ans.target = a.target_ids_size() > 0 ? a.target_ids(0) : 0;
      ans.camera = a.rule_kind() == "camera_health" ? a.evidence().cameras(0) : "";
      ans.direction = a.evidence().direction();
      channel(a.rule_id(), what).answers.push_back(ans);
    }
  }

  // Match each event to the first unmatched alarm of its channel for the
  // same target (or camera) and direction, from the event time to 2 s
  // after it (a window much wider than the budget, so a late alarm shows
  // as a delay over the budget rather than as a miss).
  constexpr double kWindowS = 2.0;
  bool all_met = true;
  std::printf("bench_alarm_eval: standard scenario, %d frames at %.0f fps, ground-truth tracks"
              " (noise %.3f m)\n", world->frameCount(), fps, noise_m);
  std::printf("  %-20s %-13s %6s %6s %9s %6s %9s %9s %9s\n", "rule", "event", "events", "alarms",
              "precision", "recall", "delay_p50", "delay_max", "budget");
  for (auto& [key, c] : channels) {
    std::vector<double> delays;
    for (Event& e : c.events) {
      for (Answer& a : c.answers) {
        if (a.matched || a.target != e.target || a.camera != e.camera) continue;
        if (!e.direction.empty() && a.direction != e.direction) continue;
        if (a.time_s < e.time_s - 1e-9 || a.time_s > e.time_s + kWindowS) continue;
        a.matched = e.matched = true;
        delays.push_back(a.time_s - e.time_s);
        break;
      }
    }
    const auto tp = static_cast<double>(delays.size());
    const double precision = c.answers.empty() ? 1.0 : tp / static_cast<double>(c.answers.size());
    const double recall = c.events.empty() ? 1.0 : tp / static_cast<double>(c.events.size());
    const double dmax = delays.empty() ? 0 : *std::max_element(delays.begin(), delays.end());
    const bool exact = precision == 1.0 && recall == 1.0;
    const bool met = exact && dmax <= c.budget_s + 1e-6;
    all_met = all_met && met;
    std::printf("  %-20s %-13s %6zu %6zu %9.3f %6.3f %8.3fs %8.3fs %8.3fs %s\n", c.rule_id.c_str(),
                c.what.c_str(), c.events.size(), c.answers.size(), precision, recall,
                percentile(delays, 50), dmax, c.budget_s, met ? "ok" : exact ? "LATE" : "WRONG");
    for (const Event& e : c.events) {
      if (!e.matched) {
        std::printf("    missed: t=%.3f target %llu %s\n", e.time_s,
                    static_cast<unsigned long long>(e.target), e.camera.c_str());
      }
    }
    for (const Answer& a : c.answers) {
      if (!a.matched) {
        std::printf("    false alarm: t=%.3f target %llu %s\n", a.time_s,
                    static_cast<unsigned long long>(a.target), a.camera.c_str());
      }
    }
  }
  std::printf("  targets (precision = recall = 1, delay <= debounce + one step): %s\n",
              all_met ? "met" : "NOT met");
  return check && !all_met ? 1 : 0;
}
