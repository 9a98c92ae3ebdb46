// bench_fusion_eval: accuracy of the fusion core on the standard scenario.
//
//   (a) default: the simulator's ground-truth boxes with Gaussian pixel noise
//       (--noise-px, default 1) on every box edge; boxes with visibility below
//       --min-visibility are dropped (the tracker would not see them), and
//       boxes cut by the image border are dropped (their bottom is not the
//       foot). Each camera's walker id is offset (camera k: 1000 k + id) so
//       it looks like a 2-D track id.
//   (b) --mot PATTERN: per camera a MOTChallenge file (frame from 1, id, x,
//       y, w, h, conf[, class, visibility]), PATTERN with {camera} replaced
//       by the camera id ("runs/{camera}.txt"; without {camera}: a folder
//       holding <camera id>.txt), e.g. the tracker's output on the rendered
//       videos, or panoptes_dataset's DIR/{camera}/gt/gt.txt as a check of
//       this path (a 9th column, visibility, is held to --min-visibility).
//   (b) --tracker: the 2-D tracker core (tracker_node, the site's tracker
//       settings per camera) run live on the rendered frames of each camera.
//   In all, boxes touching the image border are dropped: their bottom is
//   not the foot.
//   --record PATTERN writes each frame's fusion input (every field of the
//   2-D tracks) to a file, --replay PATTERN reads it back instead of (a) or
//   (b) ({scenario} in PATTERN: the scenario's name; with --tracker the
//   replayed input is scored as the tracker's): the tracker runs once,
//   fusion changes are then measured on its output in seconds.
//
// Prints 3-D RMSE of matched targets, MODA and MODP on the ground plane
// (match threshold 0.5 m, Hungarian matching per frame), ID switches of the
// global ids, and per walker the fraction of its matched frames under its
// most frequent global id. Exit code 1 when --check and a target is missed
// (RMSE <= 0.05 m and MODA >= 0.97 for (a); 0.20 m and 0.90 for (b)).

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/text_format.h>
#include <opencv2/core.hpp>

#include "panoptes/common/config.hpp"
#include "panoptes/eval/targets.hpp"
#include "panoptes/fusion/fusion.hpp"
#include "observations.hpp"
#include "panoptes/sim/world.hpp"

using namespace panoptes;
using namespace panoptes::fusion;

namespace {

constexpr double kMatchM = 0.5;  // metres, as the multi-view pedestrian benchmarks
// Targets on the tracker's output (issue 5): RMSE and MODA.
constexpr double kTrackerRmseM = 0.20, kTrackerModa = 0.90;

struct Options {
  double seconds = 0;  // 0: whole scenario
  double noise_px = 1.0;
  double min_visibility = 0.5;
  std::string mot_dir;
  bool tracker = false;
  int confirm_min_cameras = 0;  // 0: the site's setting
  bool check = false;
  bool count_coasting = true;
  bool verbose = false;
  std::string fusion_overrides;  // text-format FusionConfig fields over the site's
  std::vector<std::string> scenarios;  // "standard" or files; default the standard one
  std::string record, replay;          // fusion input files, {scenario} replaced
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--seconds") o.seconds = std::stod(next());
    else if (a == "--noise-px") o.noise_px = std::stod(next());
    else if (a == "--min-visibility") o.min_visibility = std::stod(next());
    else if (a == "--mot") o.mot_dir = next();
    else if (a == "--tracker") o.tracker = true;
    else if (a == "--confirm-min-cameras") o.confirm_min_cameras = std::stoi(next());
    else if (a == "--check") o.check = true;
    else if (a == "--confirmed-only") o.count_coasting = false;
    else if (a == "--verbose") o.verbose = true;
    else if (a == "--fusion") o.fusion_overrides = next();
    else if (a == "--scenario") o.scenarios.push_back(next());
    else if (a == "--record") o.record = next();
    else if (a == "--replay") o.replay = next();
    else {
      std::fprintf(stderr,
                   "usage: bench_fusion_eval [--scenario standard|FILE]... [--seconds S] [--noise-px P]\n"
                   "                         [--min-visibility V] [--mot PATTERN] [--tracker] [--confirm-min-cameras N]\n"
                   "                         [--confirmed-only] [--check] [--verbose] [--fusion 'FusionConfig fields']\n"
                   "                         [--record PATTERN | --replay PATTERN]\n");
      std::exit(2);
    }
  }
  if (o.scenarios.empty()) o.scenarios.push_back("standard");
  if (!o.mot_dir.empty() && o.scenarios.size() > 1) {
    std::fprintf(stderr, "--mot: one scenario at a time\n");
    std::exit(2);
  }
  return o;
}

// MOTChallenge rows of one camera, by frame index (0-based).
std::string motFile(const std::string& pattern, const std::string& camera) {
  const auto at = pattern.find("{camera}");
  if (at == std::string::npos) return pattern + "/" + camera + ".txt";
  return pattern.substr(0, at) + camera + pattern.substr(at + 8);
}

std::map<int, std::vector<Track2D>> readMot(const std::string& file, double min_visibility) {
  std::map<int, std::vector<Track2D>> rows;
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "%s: cannot open\n", file.c_str());
    std::exit(2);
  }
  std::string line;
  while (std::getline(in, line)) {
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream s(line);
    double frame = 0, id = 0, x = 0, y = 0, w = 0, h = 0;
    if (!(s >> frame >> id >> x >> y >> w >> h)) continue;
    double conf = 0, cls = 0, visibility = 1;
    if ((s >> conf >> cls >> visibility) && visibility < min_visibility) continue;
    Track2D t;
    t.id = static_cast<std::uint64_t>(id);
    t.box = {x, y, w, h};
    t.foot = {x + w / 2, y + h};
    t.state = TrackState::kConfirmed;
    rows[static_cast<int>(frame) - 1].push_back(t);
  }
  return rows;
}

// The 2-D tracks a target is made of, each with the walker whose
// ground-truth box it overlaps most and that overlap (IoU): where a false
// target comes from ("cam2:17=w5/0.81 cam3:4=-").
std::string evidence(const Targets& out, std::uint64_t global_id, const Observations& obs,
                     const sim::GroundTruthFrame& gt, const std::vector<geometry::CameraModel>& cameras) {
  std::string text;
  for (const Target& t : out.targets) {
    if (t.global_id != global_id) continue;
    for (const TrackRef& ref : t.tracks) {
      std::size_t c = 0;
      while (c < obs.size() && obs[c].camera_id != ref.camera_id) ++c;
      if (c == obs.size()) continue;
      const Track2D* track = nullptr;
      for (const Track2D& x : obs[c].tracks)
        if (x.id == ref.track_id) track = &x;
      if (track == nullptr) continue;
      std::size_t cam = 0;
      while (cam < cameras.size() && cameras[cam].id() != ref.camera_id) ++cam;
      double best = 0;
      std::uint32_t walker = 0;
      if (cam < gt.boxes.size())
        for (const auto& b : gt.boxes[cam]) {
          const cv::Rect2d r(b.x, b.y, b.w, b.h);
          const double inter = (r & track->box).area();
          const double iou = inter / (r.area() + track->box.area() - inter);
          if (iou > best) {
            best = iou;
            walker = b.walker_id;
          }
        }
      char buf[96];
      if (walker != 0)
        std::snprintf(buf, sizeof buf, " %s:%lu=w%u/%.2f", ref.camera_id.c_str(),
                      static_cast<unsigned long>(ref.track_id), walker, best);
      else
        std::snprintf(buf, sizeof buf, " %s:%lu=-", ref.camera_id.c_str(), static_cast<unsigned long>(ref.track_id));
      text += buf;
    }
  }
  return text;
}

// The 2-D tracks on a walker: per camera the track whose box overlaps its
// ground-truth box most (IoU >= 0.3) and that track's state ("cam2:17/0.81c";
// c confirmed, t tentative, o coasting): why a walker was missed.
std::string seenBy(std::uint32_t walker, const Observations& obs, const sim::GroundTruthFrame& gt,
                   const std::vector<geometry::CameraModel>& cameras) {
  std::string text;
  for (const CameraTracks& frame : obs) {
    std::size_t cam = 0;
    while (cam < cameras.size() && cameras[cam].id() != frame.camera_id) ++cam;
    if (cam >= gt.boxes.size()) continue;
    for (const auto& b : gt.boxes[cam]) {
      if (b.walker_id != walker) continue;
      const cv::Rect2d r(b.x, b.y, b.w, b.h);
      double best = 0.3;
      const Track2D* on = nullptr;
      for (const Track2D& x : frame.tracks) {
        const double inter = (r & x.box).area();
        const double iou = inter / (r.area() + x.box.area() - inter);
        if (iou > best) {
          best = iou;
          on = &x;
        }
      }
      char buf[96];
      const char* state = !on ? "" : on->state == TrackState::kConfirmed ? "c" : on->state == TrackState::kTentative ? "t" : "o";
      if (on)
        std::snprintf(buf, sizeof buf, " %s:%lu/%.2f%s", frame.camera_id.c_str(), static_cast<unsigned long>(on->id), best, state);
      else
        std::snprintf(buf, sizeof buf, " %s:-(v%.2f)", frame.camera_id.c_str(), b.visibility);
      text += buf;
    }
  }
  return text;
}

struct Result {
  std::string scenario;
  eval::Accuracy accuracy;
  bool pass = false;
};

// One scenario: fusion of its input, scored on the ground; nullopt when it
// cannot run (a bad scenario or calibration, said on stderr).
std::optional<Result> evaluate(const config::Scenario& scenario, const Options& opt) {
  std::string error;
  auto world = sim::World::create(scenario, &error);
  if (!world) {
    std::fprintf(stderr, "scenario '%s': %s\n", scenario.name().c_str(), error.c_str());
    return std::nullopt;
  }
  const config::Site& site = world->site();
  std::string models_error;
  auto models = bench::cameraModels(site, &models_error);
  if (!models) {
    std::fprintf(stderr, "%s\n", models_error.c_str());
    return std::nullopt;
  }
  const std::vector<geometry::CameraModel> cameras = std::move(*models);
  config::FusionConfig fusion_config = site.fusion();
  if (opt.confirm_min_cameras > 0) fusion_config.set_confirm_min_cameras(opt.confirm_min_cameras);
  if (!google::protobuf::TextFormat::MergeFromString(opt.fusion_overrides, &fusion_config)) {
    std::fprintf(stderr, "--fusion: cannot parse '%s'\n", opt.fusion_overrides.c_str());
    return std::nullopt;
  }
  auto fusion = Fusion::create(fusion_config, cameras);
  if (!fusion) {
    std::fprintf(stderr, "%s\n", fusion.error().str().c_str());
    return std::nullopt;
  }
  // Ground-truth boxes with noise or the live tracker (shared with
  // bench_alarm_eval); MOT files are read here.
  std::optional<bench::ObservationSource> source;
  std::string recording_error;
  auto recording = bench::Recording::open(opt.record, opt.replay, scenario.name(), &recording_error);
  if (!recording) {
    std::fprintf(stderr, "%s\n", recording_error.c_str());
    return std::nullopt;
  }
  if (opt.mot_dir.empty() && opt.replay.empty()) {
    std::string source_error;
    source = bench::ObservationSource::create(
        *world, opt.tracker ? bench::FusionInput::Tracker : bench::FusionInput::GroundTruthBoxes,
        {opt.noise_px, opt.min_visibility, 12345}, &source_error);
    if (!source) {
      std::fprintf(stderr, "%s\n", source_error.c_str());
      return std::nullopt;
    }
  }
  std::vector<std::map<int, std::vector<Track2D>>> mot;
  if (!opt.mot_dir.empty())
    for (const auto& cam : cameras) mot.push_back(readMot(motFile(opt.mot_dir, cam.id()), opt.min_visibility));

  const int frames = opt.seconds > 0 ? std::min(world->frameCount(), static_cast<int>(opt.seconds * world->fps()))
                                     : world->frameCount();
  eval::TargetScorer scorer(*world, {.match_m = kMatchM});
  for (int f = 0; f < frames; ++f) {
    const sim::GroundTruthFrame gt = world->groundTruth(f);
    Observations obs;
    if (recording->replaying() || source) {
      auto frame = recording->next(source ? &*source : nullptr, f, frames, &recording_error);
      if (!frame) {
        std::fprintf(stderr, "%s\n", recording_error.c_str());
        return std::nullopt;
      }
      obs = std::move(*frame);
    } else {
      for (std::size_t c = 0; c < cameras.size(); ++c) {
        if (world->inOutage(c, f)) continue;
        CameraTracks frame;
        frame.camera_id = cameras[c].id();
        frame.capture_time_ns = gt.time_ns;
        frame.frame_seq = static_cast<std::uint64_t>(f);
        const cv::Size size = cameras[c].imageSize();
        if (auto it = mot[c].find(f); it != mot[c].end())
          for (const Track2D& t : it->second)
            if (!(t.box.y + t.box.height >= size.height - 1.5 || t.box.x <= 0.5 || t.box.x + t.box.width >= size.width - 1.5))
              frame.tracks.push_back(t);
        obs.push_back(std::move(frame));
      }
    }
    const Targets out = fusion->fuse(obs, gt.time_ns);
    // Matched on the ground as every 3-D output is scored (eval/targets.hpp).
    std::vector<eval::GroundTarget> reported;
    for (const auto& t : out.targets)
      if (t.state == TargetState::kConfirmed || (opt.count_coasting && t.state == TargetState::kCoasting))
        reported.push_back({t.global_id, t.position.x, t.position.y});
    eval::TargetScorer::Trace trace;
    scorer.add(f, reported, opt.verbose ? &trace : nullptr);
    for (std::uint32_t w : trace.misses)
      std::printf("t=%.2f miss walker %u%s\n", f / world->fps(), w, seenBy(w, obs, gt, cameras).c_str());
    for (const auto& g : trace.false_targets)
      std::printf("t=%.2f false target %lu at (%.2f, %.2f)%s\n", f / world->fps(),
                  static_cast<unsigned long>(g.global_id), g.x, g.y, evidence(out, g.global_id, obs, gt, cameras).c_str());
    for (const auto& [w, before, now] : trace.switches)
      std::printf("t=%.2f walker %u: id %lu -> %lu\n", f / world->fps(), w, static_cast<unsigned long>(before),
                  static_cast<unsigned long>(now));
  }

  const eval::Accuracy acc = scorer.result();
  const double rmse = acc.rmse_m, moda = acc.moda;
  std::printf("bench_fusion_eval: scenario '%s', %d frames (%.1f s), %zu cameras, input %s\n",
              scenario.name().c_str(), frames, frames / world->fps(), cameras.size(),
              !opt.replay.empty() ? ("replayed " + bench::withScenario(opt.replay, scenario.name())).c_str()
              : opt.tracker ? "2-D tracker on rendered frames"
              : opt.mot_dir.empty() ? "ground-truth boxes + noise" : ("MOT files " + opt.mot_dir).c_str());
  if (opt.mot_dir.empty() && !opt.tracker)
    std::printf("  box noise %.2f px per edge, boxes with visibility < %.2f dropped\n", opt.noise_px,
                opt.min_visibility);
  std::printf("\n  walker  gt-frames  matched  global-ids  kept-one-id  switches\n");
  for (const auto& [id, ws] : acc.walkers)
    std::printf("  %6u  %9d  %7d  %10zu  %10.1f%%  %8d\n", id, ws.truth_steps, ws.matched, ws.ids.size(),
                100 * ws.keptOneId(), ws.id_switches);
  std::printf("\n  3-D RMSE (matched)   %.4f m\n", rmse);
  std::printf("  MODA                 %.4f   (gt %ld, tp %ld, fn %ld, fp %ld)\n", moda, acc.truth, acc.matched,
              acc.truth - acc.matched, acc.false_positives);
  std::printf("  MODP                 %.4f   (1 - d / %.1f m, mean over matches)\n", acc.modp, kMatchM);
  std::printf("  ID switches          %ld\n", acc.id_switches);
  std::printf("  kept one global id   %.1f%% of matched frames (mean over walkers)\n", 100 * acc.kept_one_id);
  const bool tracker_input = !opt.mot_dir.empty() || opt.tracker;
  const double rmse_target = tracker_input ? kTrackerRmseM : 0.05, moda_target = tracker_input ? kTrackerModa : 0.97;
  const bool pass = rmse <= rmse_target && moda >= moda_target;
  std::printf("  targets: RMSE <= %.2f m, MODA >= %.2f: %s\n\n", rmse_target, moda_target, pass ? "met" : "NOT met");
  return Result{scenario.name(), acc, pass};
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse(argc, argv);
  std::vector<Result> results;
  for (const auto& name : opt.scenarios) {
    std::string error;
    const auto scenario = sim::scenarioFrom(name, &error);
    if (!scenario) {
      std::fprintf(stderr, "%s", error.c_str());
      return 2;
    }
    auto r = evaluate(*scenario, opt);
    if (!r) return 2;
    results.push_back(std::move(*r));
  }
  std::printf("scenario        RMSE m   MODA   recall  precision  id switches  walkers  switches/walker  targets\n");
  bool all = true;
  for (const auto& r : results) {
    const auto& a = r.accuracy;
    std::printf("%-14s  %6.3f  %6.3f  %6.3f  %9.3f  %11ld  %7d  %15.2f  %s\n", r.scenario.c_str(), a.rmse_m, a.moda,
                a.recall, a.precision, a.id_switches, a.walkers_present,
                a.walkers_present ? static_cast<double>(a.id_switches) / a.walkers_present : 0.0,
                r.pass ? "met" : "NOT met");
    all = all && r.pass;
  }
  return opt.check && !all ? 1 : 0;
}
