// The alarm core on a scenario (the standard one by default), compared with the simulator's
// expected events: precision and recall per rule, and the delay from each
// event to its alarm (p50, max), for three inputs:
//   gt       the ground-truth 3-D tracks (target id = walker id)
//   boxes    the ground-truth 2-D boxes with 1 px noise through the fusion core
//   tracker  the 2-D tracker core on the rendered frames of the four cameras,
//            through the fusion core
// (observations.hpp builds the two fusion inputs.) Fusion's global ids are
// mapped to walkers by matching targets to walkers on the ground in every
// step (Hungarian, 0.5 m): an alarm belongs to the walker its target was
// last matched to, 0 (a false alarm) when it never was.
// Issue 6 targets: with ground-truth input precision = recall = 1.0 for every
// rule and delay <= the rule's debounce + one step; on fusion output
// precision and recall >= 0.95 (the delay is reported: it includes fusion's
// confirmation time).
//
//   bench_alarm_eval [--scenario standard|FILE]... [--input gt,boxes,tracker] [--check] [--noise-m S] [--verbose]
//                    [--record PATTERN | --replay PATTERN]
//   --scenario the built-in standard scenario or a scenario file; repeatable
//              (a table per scenario and input, then a line each)
//   --input    which inputs, comma-separated (default all three)
//   --check    exit 1 when a target is missed
//   --noise-m  gt input: add Gaussian noise of S metres to every position
//              (and S m/s to every velocity), seeded
//   --raw      fusion inputs: the engine's default options instead of
//              alarm::kTrackedInput (what alarm_node uses: minimum target
//              age, measured targets, duplicate radius); ground truth always
//              runs with the default options
//   --verbose  every alarm as it is raised or cleared
//   --trace IDS fusion inputs: every step of the targets with these global ids
//              (state, position, velocity, nearest walker)
//   --record PATTERN  tracker input: write the tracker's output, frame after
//              frame, to a file ({scenario}: the scenario's name), as
//              bench_fusion_eval --record does (the same format)
//   --replay PATTERN  tracker input: read it from such a file instead of
//              running the tracker (an alarm or fusion change measured in
//              seconds on the tracker's output of an earlier run)
//
// Event kinds and the alarm that answers each:
//   zone_enter -> RAISED of the zone_intrusion rule, zone_exit -> its CLEARED,
//   tripwire -> RAISED of the tripwire rule (with the same direction),
//   loitering -> RAISED of the loitering rule, running -> RAISED of the speed rule.
// Events whose rule_id is empty (no rule must fire) are not counted. The
// bench also adds one rule of its own, camera_health on every camera, and
// expects it when a camera's outage (World::inOutage) outlasts timeout_s.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "observations.hpp"
#include "panoptes/alarm/engine.hpp"
#include "node/messages.hpp"
#include "panoptes/common/assignment.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/eval/events.hpp"
#include "panoptes/eval/targets.hpp"
#include "panoptes/fusion/fusion.hpp"
#include "panoptes/sim/world.hpp"

namespace {

using namespace panoptes;

enum class Input { GroundTruth, Boxes, Tracker };

const char* inputName(Input in) {
  switch (in) {
    case Input::GroundTruth: return "ground-truth 3-D tracks";
    case Input::Boxes: return "ground-truth boxes + 1 px noise -> fusion";
    case Input::Tracker: return "2-D tracker on rendered frames -> fusion";
  }
  return "";
}

// What an alarm says beyond what the matching needs (for the printout).
struct AlarmInfo {
  std::uint64_t global_id = 0;
  std::string cameras;  // cameras that saw the target
  double age_s = -1;    // target age at the alarm (fusion input), seconds
};

// One rule and one kind of event (zone_enter, zone_exit, tripwire, ...).
struct Channel {
  std::string rule_id;
  std::string what;
  double budget_s = 0;        // debounce + one step
  std::vector<int> events;    // into the events
  std::vector<int> answers;   // into the alarms
};

alarm::Targets alarmTargets(const fusion::Targets& fused) {
  alarm::Targets out;
  for (const fusion::Target& t : fused.targets) {
    alarm::Target g;
    g.id = t.global_id;
    g.position = {t.position.x, t.position.y, t.position.z};
    g.velocity = {t.velocity.x, t.velocity.y, t.velocity.z};
    g.cameras = t.cameras;
    g.first_seen_ns = t.first_seen_ns;
    switch (t.state) {
      case fusion::TargetState::kTentative: g.state = alarm::TargetState::Tentative; break;
      case fusion::TargetState::kConfirmed: g.state = alarm::TargetState::Confirmed; break;
      case fusion::TargetState::kCoasting: g.state = alarm::TargetState::Coasting; break;
      case fusion::TargetState::kDeleted: g.state = alarm::TargetState::Deleted; break;
    }
    out.push_back(std::move(g));
  }
  return out;
}

struct Result {
  std::map<std::string, Channel> channels;  // key: rule_id + "/" + what
  std::size_t events = 0, alarms = 0, matched = 0;  // over every rule and kind
  bool met = true;
  double seconds = 0;  // wall time of the run
};

// The tracker input's recording: written (record) or read instead of
// running the tracker (replay); file names with the scenario's name in.
struct TrackerFiles {
  std::string record, replay;
};

std::optional<Result> evaluate(const sim::World& world, const std::string& scenario_name, Input input, double noise_m,
                               bool verbose, const std::set<std::uint64_t>& trace, bool raw,
                               const TrackerFiles& files) {
  const auto wall0 = std::chrono::steady_clock::now();
  std::mt19937 rng(6);
  std::normal_distribution<double> jitter(0.0, 1.0);
  auto noisy = [&](double v) { return noise_m > 0 ? v + noise_m * jitter(rng) : v; };
  const double fps = world.fps();
  const double step_s = 1.0 / fps;
  config::Site site = world.site();
  // The bench's own camera-health rule (the standard site has none).
  constexpr double kHealthTimeout = 1.0;
  auto* health = site.add_rules();
  health->set_id("bench_camera_health");
  health->set_kind(config::RULE_CAMERA_HEALTH);
  health->set_timeout_s(kHealthTimeout);

  // Ground truth: the rules as they are; fusion output: what alarm_node uses.
  const bool tracked = input != Input::GroundTruth && !raw;
  auto made = alarm::Engine::create(site, tracked ? alarm::kTrackedInput : alarm::EngineOptions{});
  if (!made.ok()) {
    std::fprintf(stderr, "site: %s\n", made.error().str().c_str());
    return std::nullopt;
  }
  alarm::Engine& engine = *made;

  std::optional<bench::ObservationSource> source;
  std::optional<fusion::Fusion> fusion;
  std::optional<bench::Recording> recording;
  if (input != Input::GroundTruth) {
    std::string error;
    // Only the tracker's output is recorded or replayed.
    const TrackerFiles none;
    const TrackerFiles& used = input == Input::Tracker ? files : none;
    recording = bench::Recording::open(used.record, used.replay, scenario_name, &error);
    if (!recording) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return std::nullopt;
    }
    // A replay needs the source only for the cameras' models.
    const bool live_tracker = input == Input::Tracker && !recording->replaying();
    source = bench::ObservationSource::create(
        world, live_tracker ? bench::FusionInput::Tracker : bench::FusionInput::GroundTruthBoxes, {}, &error);
    if (!source) {
      std::fprintf(stderr, "%s\n", error.c_str());
      return std::nullopt;
    }
    auto f = fusion::Fusion::create(site.fusion(), source->cameras());
    if (!f) {
      std::fprintf(stderr, "fusion: %s\n", f.error().str().c_str());
      return std::nullopt;
    }
    fusion.emplace(std::move(*f));
  }

  Result result;
  auto channel = [&](const std::string& rule_id, const std::string& what) -> Channel& {
    Channel& c = result.channels[rule_id + "/" + what];
    c.rule_id = rule_id;
    c.what = what;
    for (const auto& r : site.rules()) {
      if (r.id() == rule_id) c.budget_s = r.debounce_s() + step_s;
    }
    return c;
  };
  std::vector<eval::ExpectedAlarm> events = eval::expectedAlarms(world, true);
  for (std::size_t i = 0; i < events.size(); ++i)
    channel(events[i].rule_id, events[i].kind).events.push_back(static_cast<int>(i));
  std::vector<eval::ReportedAlarm> alarms;
  std::vector<AlarmInfo> info;

  // Feed every frame; every camera not in its outage is seen at this frame.
  const std::int64_t t0 = world.startTimeNs();
  const auto& cams = world.cameras();
  std::vector<double> outage_start(cams.size(), -1);
  std::map<std::uint64_t, std::uint64_t> walker_of;  // global id -> walker last matched to it
  AssignmentScratch scratch;
  for (int f = 0; f < world.frameCount(); ++f) {
    const std::int64_t t = t0 + static_cast<std::int64_t>(std::llround(f * 1e9 / fps));
    const std::vector<sim::WalkerState> walkers = world.walkers(f);
    alarm::Targets targets;
    if (input == Input::GroundTruth) {
      for (const sim::WalkerState& w : walkers) {
        if (!w.active) continue;
        alarm::Target g;
        g.id = w.id;
        g.position = {noisy(w.position.x), noisy(w.position.y), w.position.z};
        g.velocity = {noisy(w.velocity.x), noisy(w.velocity.y), w.velocity.z};
        g.cameras = {"gt"};
        targets.push_back(std::move(g));
        walker_of[w.id] = w.id;
      }
    } else {
      std::string error;
      const auto obs = recording->next(&*source, f, world.frameCount(), &error);
      if (!obs) {
        std::fprintf(stderr, "%s\n", error.c_str());
        return std::nullopt;
      }
      targets = alarmTargets(fusion->fuse(*obs, t));
      // Global ids to walkers: this step's matching on the ground (every
      // target, tentative ones too: an alarm may name any).
      std::vector<const sim::WalkerState*> truth;
      for (const auto& w : walkers)
        if (w.active) truth.push_back(&w);
      std::vector<eval::GroundTarget> ground;
      for (const alarm::Target& g : targets) ground.push_back({g.id, g.position.x, g.position.y});
      const std::vector<int> assignment = eval::matchToWalkers(truth, ground, 0.5, &scratch);
      for (const alarm::Target& g : targets) {
        if (trace.count(g.id) == 0) continue;
        double nearest = 1e9;
        std::uint32_t who = 0;
        for (const auto* w : truth) {
          const double d = std::hypot(w->position.x - g.position.x, w->position.y - g.position.y);
          if (d < nearest) nearest = d, who = w->id;
        }
        std::printf("    trace t=%.3f target %llu state %d at (%.2f, %.2f) v (%.2f, %.2f) cameras %zu, walker %u at %.2f m\n",
                    f / fps, static_cast<unsigned long long>(g.id), static_cast<int>(g.state), g.position.x,
                    g.position.y, g.velocity.x, g.velocity.y, g.cameras.size(), who, nearest);
      }
      for (std::size_t r = 0; r < truth.size(); ++r) {
        const int k = assignment[r];
        if (k >= 0) walker_of[targets[static_cast<std::size_t>(k)].id] = truth[r]->id;
      }
    }
    alarm::StepContext ctx;
    for (std::size_t c = 0; c < cams.size(); ++c) {
      if (!world.inOutage(c, f)) {
        ctx.cameras.push_back({cams[c].id(), t});
        if (outage_start[c] >= 0) {
          // The outage ended; it is expected as an alarm if it outlasted the timeout.
          const double last_seen = outage_start[c] - step_s;
          if ((f / fps) - last_seen > kHealthTimeout) {
            eval::ExpectedAlarm e;
            e.time_s = last_seen + kHealthTimeout;
            e.rule_id = "bench_camera_health";
            e.kind = "camera_health";
            e.camera = cams[c].id();
            channel(e.rule_id, e.kind).events.push_back(static_cast<int>(events.size()));
            events.push_back(e);
          }
          outage_start[c] = -1;
        }
      } else if (outage_start[c] < 0) {
        outage_start[c] = f / fps;
      }
    }
    for (const msg::Alarm& a : alarm_node::toMessages(engine.step(targets, t, ctx))) {
      if (verbose) {
        std::printf("    t=%.3f %s %s: %s\n", toSeconds(a.time_ns() - t0), msg::AlarmState_Name(a.state()).c_str(),
                    a.rule_id().c_str(), a.message().c_str());
      }
      eval::ReportedAlarm r = eval::reportedAlarm(a, t0);
      if (r.kind.empty()) continue;
      AlarmInfo x;
      if (a.target_ids_size() > 0) {
        x.global_id = a.target_ids(0);
        const auto w = walker_of.find(x.global_id);
        r.walker_id = w != walker_of.end() ? static_cast<std::uint32_t>(w->second) : 0;
      }
      for (const auto& cam : a.evidence().cameras()) x.cameras += (x.cameras.empty() ? "" : ",") + cam;
      for (const alarm::Target& g : targets)
        if (g.id == x.global_id && g.first_seen_ns > 0) x.age_s = toSeconds(t - g.first_seen_ns);
      channel(r.rule_id, r.kind).answers.push_back(static_cast<int>(alarms.size()));
      alarms.push_back(std::move(r));
      info.push_back(x);
    }
  }

  // Each event matched to the first alarm of its rule and kind for the
  // same walker (or camera) and direction, from the event time to 2 s after
  // it (a window much wider than the budget, so a late alarm shows as a
  // delay over the budget rather than as a miss): eval::matchEvents.
  // Ground truth answers no event early. Fusion's positions are off by
  // 0.1-0.15 m (its RMSE): at walking speed an alarm may come up to 0.3 s
  // before its event (a zone left 0.1 m beyond its edge: standard walker 4
  // cleared 0.13 s before).
  constexpr double kWindowS = 2.0, kFusedEarlyS = 0.3;
  const eval::EventReport report = eval::matchEvents(
      events, alarms, &world, {.early_s = input == Input::GroundTruth ? 1e-9 : kFusedEarlyS, .late_s = kWindowS});
  std::vector<int> answer_of(events.size(), -1);  // event -> alarm
  std::vector<char> answered(alarms.size(), 0);
  for (const auto& r : report.expected) {
    if (r.alarm < 0) continue;
    answer_of[static_cast<std::size_t>(r.index)] = r.alarm;
    answered[static_cast<std::size_t>(r.alarm)] = 1;
  }
  const bool fused = input != Input::GroundTruth;
  std::printf("\n  input: %s (%d frames at %.0f fps), engine options %s\n", inputName(input), world.frameCount(),
              fps, tracked ? "kTrackedInput" : "default");
  std::printf("  %-20s %-13s %6s %6s %9s %6s %9s %9s %9s\n", "rule", "event", "events", "alarms",
              "precision", "recall", "delay_p50", "delay_max", "budget");
  for (auto& [key, c] : result.channels) {
    std::vector<double> delays;
    for (int e : c.events)
      if (answer_of[static_cast<std::size_t>(e)] >= 0)
        delays.push_back(alarms[static_cast<std::size_t>(answer_of[static_cast<std::size_t>(e)])].time_s -
                         events[static_cast<std::size_t>(e)].time_s);
    const auto tp = static_cast<double>(delays.size());
    result.events += c.events.size();
    result.alarms += c.answers.size();
    result.matched += delays.size();
    const double precision = c.answers.empty() ? 1.0 : tp / static_cast<double>(c.answers.size());
    const double recall = c.events.empty() ? 1.0 : tp / static_cast<double>(c.events.size());
    const double dmax = delays.empty() ? 0 : *std::max_element(delays.begin(), delays.end());
    const char* verdict = "ok";
    if (fused) {
      if (precision < 0.95 || recall < 0.95) verdict = "WRONG";
    } else if (precision != 1.0 || recall != 1.0) {
      verdict = "WRONG";
    } else if (dmax > c.budget_s + 1e-6) {
      verdict = "LATE";
    }
    result.met = result.met && std::strcmp(verdict, "ok") == 0;
    std::printf("  %-20s %-13s %6zu %6zu %9.3f %6.3f %8.3fs %8.3fs %8.3fs %s\n", c.rule_id.c_str(),
                c.what.c_str(), c.events.size(), c.answers.size(), precision, recall,
                percentile(delays, 50), dmax, fused ? 0.0 : c.budget_s, verdict);
    for (int i : c.events) {
      const auto& e = events[static_cast<std::size_t>(i)];
      if (answer_of[static_cast<std::size_t>(i)] < 0)
        std::printf("    missed: t=%.3f walker %u %s %s\n", e.time_s, e.walker_id, e.camera.c_str(), e.direction.c_str());
    }
    for (int i : c.answers) {
      if (answered[static_cast<std::size_t>(i)]) continue;
      const auto& a = alarms[static_cast<std::size_t>(i)];
      const auto& x = info[static_cast<std::size_t>(i)];
      std::printf("    false alarm: t=%.3f walker %u (target %llu, age %.2f s, cameras %s) %s %s\n", a.time_s,
                  a.walker_id, static_cast<unsigned long long>(x.global_id), x.age_s, x.cameras.c_str(),
                  a.camera.c_str(), a.direction.c_str());
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::printf("  %s: %s (%.1f s)\n",
              fused ? "target (precision, recall >= 0.95)"
                    : "target (precision = recall = 1, delay <= debounce + one step)",
              result.met ? "met" : "NOT met", result.seconds);
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  bool check = false;
  bool verbose = false;
  bool raw = false;
  double noise_m = 0;
  std::set<std::uint64_t> trace;
  TrackerFiles files;
  std::vector<Input> inputs = {Input::GroundTruth, Input::Boxes, Input::Tracker};
  std::vector<std::string> scenarios;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--check") == 0) {
      check = true;
    } else if (std::strcmp(argv[i], "--raw") == 0) {
      raw = true;
    } else if (std::strcmp(argv[i], "--verbose") == 0) {
      verbose = true;
    } else if (std::strcmp(argv[i], "--scenario") == 0 && i + 1 < argc) {
      scenarios.emplace_back(argv[++i]);
    } else if (std::strcmp(argv[i], "--noise-m") == 0 && i + 1 < argc) {
      noise_m = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--trace") == 0 && i + 1 < argc) {
      std::stringstream list(argv[++i]);
      for (std::string id; std::getline(list, id, ',');) trace.insert(std::strtoull(id.c_str(), nullptr, 10));
    } else if (std::strcmp(argv[i], "--record") == 0 && i + 1 < argc) {
      files.record = argv[++i];
    } else if (std::strcmp(argv[i], "--replay") == 0 && i + 1 < argc) {
      files.replay = argv[++i];
    } else if (std::strcmp(argv[i], "--input") == 0 && i + 1 < argc) {
      inputs.clear();
      std::stringstream list(argv[++i]);
      for (std::string name; std::getline(list, name, ',');) {
        if (name == "gt") inputs.push_back(Input::GroundTruth);
        else if (name == "boxes") inputs.push_back(Input::Boxes);
        else if (name == "tracker") inputs.push_back(Input::Tracker);
        else {
          std::fprintf(stderr, "--input: unknown input '%s' (gt, boxes, tracker)\n", name.c_str());
          return 2;
        }
      }
    } else {
      std::fprintf(stderr,
                   "usage: bench_alarm_eval [--scenario standard|FILE]... [--input gt,boxes,tracker] [--check]\n"
                   "                        [--noise-m S] [--raw] [--verbose] [--trace ID,ID...]\n"
                   "                        [--record PATTERN | --replay PATTERN]\n");
      return 2;
    }
  }
  if (scenarios.empty()) scenarios.emplace_back("standard");
  struct Line {
    std::string scenario;
    Input input;
    Result result;
  };
  std::vector<Line> lines;
  bool all_met = true;
  for (const std::string& name : scenarios) {
    std::string error;
    const auto scenario = sim::scenarioFrom(name, &error);
    auto world = scenario ? sim::World::create(*scenario, &error) : std::nullopt;
    if (!world) {
      std::fprintf(stderr, "--scenario %s: %s\n", name.c_str(), error.c_str());
      return 2;
    }
    std::printf("bench_alarm_eval: scenario '%s' (%zu cameras, %d frames), rules of its site (gt noise %.3f m)\n",
                world->site().name().c_str(), world->cameras().size(), world->frameCount(), noise_m);
    for (const Input in : inputs) {
      auto r = evaluate(*world, scenario->name(), in, noise_m, verbose, trace, raw, files);
      if (!r) return 1;
      all_met = all_met && r->met;
      lines.push_back({world->site().name(), in, std::move(*r)});
    }
    std::printf("\n");
  }
  std::printf("summary: %-14s %-42s %6s %6s %7s %9s %6s\n", "scenario", "input", "events", "alarms", "matched",
              "precision", "recall");
  for (const Line& l : lines) {
    const double precision = l.result.alarms == 0 ? 1.0 : static_cast<double>(l.result.matched) / l.result.alarms;
    const double recall = l.result.events == 0 ? 1.0 : static_cast<double>(l.result.matched) / l.result.events;
    std::printf("         %-14s %-42s %6zu %6zu %7zu %9.3f %6.3f  %s\n", l.scenario.c_str(), inputName(l.input),
                l.result.events, l.result.alarms, l.result.matched, precision, recall, l.result.met ? "met" : "NOT met");
  }
  std::printf("\n  all targets: %s\n", all_met ? "met" : "NOT met");
  return check && !all_met ? 1 : 0;
}
