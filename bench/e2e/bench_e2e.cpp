// End to end: latency from capture to the published 3-D target and to the
// alarm (p50, p99), CPU per node and frames dropped, with the whole system
// running as the demo runs it (deploy/run-local.sh: four camera nodes of
// 640x480 at 15 fps on Cyclone DDS, four trackers, fusion and alarms on Fast
// DDS, each its own process) on the standard scenario or any scenario file
// (--scenario, as many cameras as it has). The site gets one
// extra rule, a zone over the whole area, so that every target raises an
// alarm that is updated each second: enough alarm messages for a p99.
//
// --cameras N puts N cameras of 640x480 around the scenario's area instead
// of its own (on a ring 1 m outside it, at 3.4-4.2 m, each looking across
// the area: every point seen by several), each a synthetic camera node
// rendering the scenario live, with a tracker each, as deployed. --record
// turns the recording outputs on (each tracker's --record, then the mosaic
// and map), as the demo runs by default; without it the run is
// --no-videos.
//
// Printed beside two baselines of the same run: one bus hop of a 640x480
// frame (Cyclone DDS -> Fast DDS at 15 Hz, as camera -> tracker, measured
// here just before the system starts) and the frame period. PASS/FAIL per
// target: capture -> alarm p50 <= 40 ms and p99 <= 100 ms, no frame dropped
// by any tracker.
//
//   bench_e2e [--scenario FILE] [--cameras N] [--record] [--seconds S] [--out DIR] [--strict]
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <vector>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/sim/world.hpp"
#include "support/files.hpp"
#include "support/process.hpp"
#include "support/site_text.hpp"

using namespace panoptes;
namespace fs = std::filesystem;
using testing::slurp;
using google::protobuf::Struct;
using google::protobuf::Value;

namespace {

constexpr std::uint32_t kDomain = 78;  // this bench's own DDS domain
constexpr double kTargetP50Ms = 40, kTargetP99Ms = 100;
// The scenario starts this long after the site is written. The ten nodes
// need it: with 5 s the cameras came up 0.7-1.5 s late (the world is built
// first) and skipped to the frame due then, and their next 13 frames or so
// went out before discovery had matched their tracker: 1-2 s of every
// camera that its tracker never saw (2-3 % of the frames expected), which
// no tracker or bus counter could count.
constexpr double kStartInS = 8;

// One hop of a 640x480 BGR frame, the cameras' vendor's publisher -> a
// Fast DDS subscriber (as a tracker), paced at 15 Hz: one-way latency
// samples in ms.
std::vector<double> frameHop(int frames, bus::Vendor camera_vendor) {
  const std::string partition = "bench-e2e-hop-" + std::to_string(getpid());
  bus::ParticipantOptions po, so;
  po.vendor = camera_vendor;
  so.vendor = bus::Vendor::FastDds;
  po.domain_id = so.domain_id = kDomain;
  po.partition = so.partition = partition;
  auto pub_p = bus::Participant::open(po);
  auto sub_p = bus::Participant::open(so);
  std::mutex mutex;
  std::vector<double> ms;
  // On a channel of its own, as a camera's frames go to its tracker.
  bus::Subscriber<msg::Frame> sub(
      *sub_p, bus::Topic::Frames,
      [&](bus::Sample<msg::Frame>&& s) {
        std::lock_guard lock(mutex);
        ms.push_back(toMs(s.info.receive_ns - s.info.stamp_ns));
      },
      64, bus::Channels::one("hop"));
  bus::Publisher<msg::Frame> pub(*pub_p, bus::Topic::Frames, "hop");
  msg::Frame f;
  f.set_camera_id("hop");
  f.set_width(640);
  f.set_height(480);
  f.set_encoding(msg::BGR8);
  f.set_data(std::string(640 * 480 * 3, '\x5a'));
  // Discovery: publish until the first arrives (at most 10 s), then measure.
  const Nanos deadline = steadyNs() + 10 * kNsPerSecond;
  for (std::uint64_t seq = 1;; ++seq) {
    f.set_seq(seq);
    f.set_capture_time_ns(wallNs());
    pub.publish(f, "hop", f.capture_time_ns());
    std::this_thread::sleep_for(std::chrono::milliseconds(67));
    std::lock_guard lock(mutex);
    if (!ms.empty() || steadyNs() > deadline) break;
  }
  {
    std::lock_guard lock(mutex);
    ms.clear();
  }
  const Nanos period = kNsPerSecond / 15;
  Nanos next = steadyNs();
  for (int i = 0; i < frames; ++i) {
    f.set_seq(static_cast<std::uint64_t>(1000 + i));
    f.set_capture_time_ns(wallNs());
    pub.publish(f, "hop", f.capture_time_ns());
    next += period;
    std::this_thread::sleep_for(std::chrono::nanoseconds(std::max<Nanos>(0, next - steadyNs())));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::lock_guard lock(mutex);
  return ms;
}

const Value* at(const Struct& s, const std::string& path) {
  const Struct* cur = &s;
  std::size_t from = 0;
  while (true) {
    const auto dot = path.find('.', from);
    auto it = cur->fields().find(path.substr(from, dot == std::string::npos ? std::string::npos : dot - from));
    if (it == cur->fields().end()) return nullptr;
    if (dot == std::string::npos) return &it->second;
    cur = &it->second.struct_value();
    from = dot + 1;
  }
}
double num(const Struct& s, const std::string& path) {
  const Value* v = at(s, path);
  return v ? v->number_value() : 0;
}

const char* verdict(bool ok) { return ok ? "PASS" : "FAIL"; }

// `scenario` with its cameras replaced by n cameras of 640x480 (hfov 78)
// on a ring 1 m outside its area, at heights 3.4, 3.8 and 4.2 m in turn,
// each looking at a point between the area's centre and its own side.
config::Scenario withCameras(const config::Scenario& scenario, int n) {
  config::Scenario out = scenario;
  config::Site& site = *out.mutable_site();
  site.clear_cameras();
  out.clear_camera_poses();
  const double cx = 0.5 * (site.area_min_x() + site.area_max_x()), cy = 0.5 * (site.area_min_y() + site.area_max_y());
  const double rx = 0.5 * (site.area_max_x() - site.area_min_x()) + 1, ry = 0.5 * (site.area_max_y() - site.area_min_y()) + 1;
  for (int k = 0; k < n; ++k) {
    const std::string id = "cam" + std::to_string(k + 1);
    auto* cam = site.add_cameras();
    cam->set_id(id);
    cam->mutable_synthetic();
    constexpr double kPi = 3.14159265358979323846;
    const double a = 2 * kPi * k / n + kPi / 4;  // the first at a corner, as the standard cam1
    const double x = cx + rx * std::cos(a) * std::sqrt(2.0), y = cy + ry * std::sin(a) * std::sqrt(2.0);
    auto* pose = out.add_camera_poses();
    pose->set_camera(id);
    pose->mutable_position()->set_x(std::clamp(x, site.area_min_x() - 1, site.area_max_x() + 1));
    pose->mutable_position()->set_y(std::clamp(y, site.area_min_y() - 1, site.area_max_y() + 1));
    pose->mutable_position()->set_z(3.4 + 0.4 * (k % 3));
    pose->mutable_look_at()->set_x(cx + 0.25 * (pose->position().x() - cx));
    pose->mutable_look_at()->set_y(cy + 0.25 * (pose->position().y() - cy));
    pose->mutable_look_at()->set_z(0);
    pose->set_hfov_deg(78);
  }
  out.set_name(scenario.name() + "-" + std::to_string(n) + "cams");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags("bench_e2e", "End-to-end latency (capture to 3-D target and to alarm), CPU per node, dropped frames.");
  flags.option("seconds", "S", "seconds of the scenario to run (default: all of it; the standard one lasts 60)")
      .option("scenario", "FILE", "a scenario file (default: the built-in standard scenario)")
      .option("cameras", "N", "N cameras around the scenario's area instead of its own (1..32)")
      .flag("record", "recording on: each tracker records its camera (--record), then the mosaic and map are written")
      .option("camera-dds", "VENDOR", "the camera nodes' DDS vendor (default: cyclonedds, as the demo; fastdds: "
                                      "every node on Fast DDS)")
      .option("out", "DIR", "run folder to keep (default: a temporary one, removed)")
      .flag("strict", "exit 1 when a target is missed (default: only when nothing could be measured)");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  std::string scenario_file = flags.get("scenario");
  std::string error;
  auto scenario = sim::scenarioFrom(scenario_file.empty() ? "standard" : scenario_file, &error);
  if (!scenario) {
    std::cerr << "bench_e2e: --scenario " << scenario_file << ": " << error << "\n";
    return 2;
  }
  const bool record = flags.isSet("record");
  const std::string camera_dds_flag = flags.isSet("camera-dds") ? flags.get("camera-dds") : "cyclonedds";
  const auto camera_vendor = bus::parseVendor(camera_dds_flag);
  if (!camera_vendor) {
    std::cerr << "bench_e2e: --camera-dds " << camera_dds_flag << ": not a vendor (fastdds or cyclonedds)\n";
    return 2;
  }
  const std::string camera_dds(bus::vendorName(*camera_vendor));
  const bool cameras_on_fast = *camera_vendor == bus::Vendor::FastDds;
  const bool keep = flags.isSet("out");
  const fs::path dir = keep ? fs::path(flags.get("out")) : fs::temp_directory_path() / ("bench-e2e-" + std::to_string(getpid()));
  fs::create_directories(dir);
  if (flags.isSet("cameras")) {
    const auto n = flags.getInt("cameras", std::cerr);
    if (!n || *n < 1 || *n > 32) {
      std::cerr << "bench_e2e: --cameras must be a whole number within 1..32\n";
      return 2;
    }
    scenario = withCameras(*scenario, static_cast<int>(*n));
    scenario_file = (dir / "scenario.pbtxt").string();
    std::string text;
    google::protobuf::TextFormat::PrintToString(*scenario, &text);
    std::ofstream(scenario_file) << text;
    if (!sim::World::create(*scenario, &error)) {
      std::cerr << "bench_e2e: the scenario with " << *n << " cameras: " << error << "\n";
      return 1;
    }
  }
  const double duration = scenario->duration_s();
  std::optional<double> seconds = duration;
  if (flags.isSet("seconds")) seconds = flags.getDouble("seconds", std::cerr);
  if (!seconds || *seconds < 5 || *seconds > duration) {
    std::cerr << "bench_e2e: --seconds must be within 5.." << duration << " (the scenario's length)\n";
    return 2;
  }
  const int cameras = scenario->site().cameras_size();
  const std::string bin = std::string(BUILD_DIR) + "/bin";

  // Baseline 1: one bus hop of a frame, in this run.
  const std::vector<double> hop = frameHop(45, *camera_vendor);
  if (hop.empty()) {
    std::cerr << "bench_e2e: no frame crossed the bus in the baseline\n";
    return 1;
  }
  const double hop50 = percentile(hop, 50), hop99 = percentile(hop, 99);
  const double period_ms = 1000.0 / 15;

  // The site: the scenario's, starting kStartInS from now, plus a zone over
  // the whole area (and 1 m around it) whose intrusion rule fires for every
  // target.
  const std::string site = (dir / "site.pbtxt").string();
  {
    std::vector<std::string> source = {"--standard"};
    if (!scenario_file.empty()) source = {"--scenario", fs::absolute(scenario_file).string()};
    std::vector<std::string> args = {bin + "/panoptes_site"};
    args.insert(args.end(), source.begin(), source.end());
    args.insert(args.end(), {"--out", site, "--start-in", std::to_string(kStartInS), "--no-log-sink"});
    testing::Process p(args, {}, (dir / "site.log").string());
    if (p.wait(std::chrono::seconds(30)) != 0) {
      std::cerr << "bench_e2e: panoptes_site failed:\n" << slurp(dir / "site.log");
      return 1;
    }
    const config::Site& a = scenario->site();
    std::ofstream(site, std::ios::app)
        << "\n# bench_e2e: every target in the area raises an alarm, updated each second.\n"
        << testing::wholeAreaRule(a, "bench_all");
  }
  const std::string run_dir = (dir / "run").string();
  const double run_s = kStartInS + *seconds + 1;  // start delay, scenario, the last steps
  std::vector<std::string> run_args = {"/bin/bash", std::string(SOURCE_DIR) + "/deploy/run-local.sh", "--build-dir",
                                       BUILD_DIR, "--out", run_dir, "--config", site, "--seconds", std::to_string(run_s),
                                       "--camera-dds", camera_dds};
  if (!record) run_args.push_back("--no-videos");
  testing::Process run(run_args, {"PANOPTES_DOMAIN=" + std::to_string(kDomain)}, (dir / "run.log").string());
  const auto code = run.wait(std::chrono::milliseconds(static_cast<long>((run_s + 60) * 1000)));
  if (!code || *code != 0) {
    run.signal(SIGINT);
    run.wait(std::chrono::seconds(30));
    std::cerr << "bench_e2e: the run failed or hung; " << (dir / "run.log").string() << ":\n" << slurp(dir / "run.log");
    return 1;
  }
  Struct s;
  if (!google::protobuf::util::JsonStringToMessage(slurp(fs::path(run_dir) / "summary.json"), &s).ok()) {
    std::cerr << "bench_e2e: no summary.json in " << run_dir << "\n" << slurp(dir / "run.log");
    return 1;
  }

  const double t50 = num(s, "latency.capture_to_target_ms.p50"), t99 = num(s, "latency.capture_to_target_ms.p99");
  const double a50 = num(s, "latency.capture_to_alarm_any_state_ms.p50");
  const double a99 = num(s, "latency.capture_to_alarm_any_state_ms.p99");
  const double r50 = num(s, "latency.capture_to_alarm_ms.p50"), r99 = num(s, "latency.capture_to_alarm_ms.p99");
  const int tn = static_cast<int>(num(s, "latency.capture_to_target_ms.count"));
  const int an = static_cast<int>(num(s, "latency.capture_to_alarm_any_state_ms.count"));
  const int rn = static_cast<int>(num(s, "latency.capture_to_alarm_ms.count"));

  std::printf("bench_e2e: %d cameras at %.0f fps (scenario '%s', %.0f s), cameras on %s, trackers,\n"
              "fusion and alarms on Fast DDS; latency from capture to a listener's receipt, after a 2 s warm-up\n",
              cameras, scenario->fps(), scenario->name().c_str(), *seconds, cameras_on_fast ? "Fast DDS" : "Cyclone DDS");
  std::printf("baselines: one bus hop of a 640x480 frame (%s -> Fast, 15 Hz, %zu frames) p50 %.2f ms, p99 %.2f ms;"
              " frame period %.1f ms\n\n",
              cameras_on_fast ? "Fast" : "Cyclone", hop.size(), hop50, hop99, period_ms);
  std::printf("%-34s %8s %8s %7s %9s %9s %12s  %s\n", "figure", "p50 ms", "p99 ms", "samples", "p50/hop", "p50/period",
              "target", "result");
  auto row = [&](const char* name, double p50, double p99, int n, const char* target, const char* result) {
    std::printf("%-34s %8.1f %8.1f %7d %9.1f %9.2f %12s  %s\n", name, p50, p99, n, hop50 > 0 ? p50 / hop50 : 0,
                p50 / period_ms, target, result);
  };
  const bool p50_ok = an > 0 && a50 <= kTargetP50Ms, p99_ok = an > 0 && a99 <= kTargetP99Ms;
  row("capture -> 3-D target", t50, t99, tn, "-", "");
  row("capture -> alarm (all messages)", a50, a99, an, "p50 <= 40", verdict(p50_ok));
  std::printf("%-34s %8s %8s %7s %9s %9s %12s  %s\n", "", "", "", "", "", "", "p99 <= 100", verdict(p99_ok));
  row("capture -> alarm (raised only)", r50, r99, rn, "-", "");

  std::printf("\nCPU per node (%% of one core, mean over the run's statuses; the machine has %u cores):\n",
              std::thread::hardware_concurrency());
  const Value* nodes = at(s, "nodes");
  if (nodes)
    for (const auto& n : nodes->list_value().values()) {
      const auto& x = n.struct_value();
      std::printf("  %-16s %6.1f %%  (max %5.1f %%)\n", at(x, "id")->string_value().c_str(), num(x, "cpu_percent_mean"),
                  num(x, "cpu_percent_max"));
    }
  const double total_cpu = num(s, "total_cpu_percent");
  std::printf("  %-16s %6.1f %%  = %.2f of the machine\n", "total", total_cpu,
              total_cpu / (100.0 * std::max(1u, std::thread::hardware_concurrency())));
  // Per camera: its camera node and its tracker (with the recorder's
  // thread inside the tracker when recording).
  double camera_cpu = 0, tracker_cpu = 0, recorder_cpu = 0;
  if (nodes)
    for (const auto& n : nodes->list_value().values()) {
      const auto& x = n.struct_value();
      const std::string role = at(x, "role") ? at(x, "role")->string_value() : "";
      if (role == "camera") camera_cpu += num(x, "cpu_percent_mean");
      if (role == "tracker") tracker_cpu += num(x, "cpu_percent_mean");
    }
  if (const Value* t = at(s, "trackers"))
    for (const auto& v : t->list_value().values()) recorder_cpu += num(v.struct_value(), "record_cpu_percent");
  std::printf("  per camera: %.1f %% (camera node %.1f %% + tracker %.1f %%, of which the recorder %.1f %%)\n",
              (camera_cpu + tracker_cpu) / cameras, camera_cpu / cameras, tracker_cpu / cameras, recorder_cpu / cameras);

  double dropped = 0, lost = 0, received = 0;
  if (const Value* t = at(s, "trackers"))
    for (const auto& v : t->list_value().values()) {
      dropped += num(v.struct_value(), "dropped_frames");
      lost += num(v.struct_value(), "lost_frames");
      received += num(v.struct_value(), "frames_received");
    }
  const double expected_frames = cameras * scenario->fps() * *seconds;
  const bool keeps_up = dropped == 0 && lost == 0 && received > 0;
  std::printf("\nframes at the trackers: %.0f received (%.2f of %d x %.0f fps x %.0f s), %.0f dropped (queue full), %.0f lost"
              " on the bus   target 0 dropped  %s\n",
              received, received / expected_frames, cameras, scenario->fps(), *seconds, dropped, lost, verdict(keeps_up));
  if (const Value* t = at(s, "trackers"))
    for (const auto& v : t->list_value().values()) {
      const auto& x = v.struct_value();
      const Value* id = at(x, "camera");
      std::printf("  %-8s %5.0f received, %3.0f dropped, %3.0f lost\n", id ? id->string_value().c_str() : "?",
                  num(x, "frames_received"), num(x, "dropped_frames"), num(x, "lost_frames"));
    }
  std::printf("3-D accuracy on the same run: RMSE %.3f m, MODA %.3f, recall %.3f, precision %.3f, %.0f id switches\n",
              num(s, "accuracy.rmse_m"), num(s, "accuracy.moda"), num(s, "accuracy.recall"), num(s, "accuracy.precision"),
              num(s, "accuracy.id_switches"));
  std::printf("expected events (the scenario's rules; the bench's whole-area rule is not among them): %.0f, %.0f matched,"
              " %.0f missed\n",
              num(s, "alarms.expected.events"), num(s, "alarms.expected.matched"), num(s, "alarms.expected.missed"));
  if (keep) std::printf("run folder: %s\n", run_dir.c_str());
  else fs::remove_all(dir);
  if (tn == 0 || an == 0) {
    std::fprintf(stderr, "bench_e2e: nothing measured (no 3-D steps or no alarms)\n");
    return 1;
  }
  return flags.isSet("strict") && !(p50_ok && p99_ok && keeps_up) ? 1 : 0;
}
