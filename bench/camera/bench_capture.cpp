// The capture path: a camera served by a real RTSP server (panoptes_test_rtsp
// on gst-rtsp-server, H.264, 127.0.0.1) through camera_node to tracker_node,
// beside the same video read from a file in the same run (the baseline).
// Both at the scenario camera's size and rate (the standard scenario's cam1:
// 640x480, 15 fps), real time, the real executables on the loopback DDS
// profiles (camera on Cyclone DDS, tracker on Fast DDS, as deployed).
//
// Printed per source: frames in and out, the tracker's drops, latency from
// the frame's capture stamp to its Tracks2D at this process (p50, p99), and
// CPU of the camera node and of the tracker (their statuses, % of one core),
// then RTSP / file ratios. The RTSP figure's camera CPU holds the H.264
// decode; its latency starts at the stamp, which the camera node takes when
// a frame is decoded: the encoder, RTP and FFmpeg's buffering before it are
// the server's and the network's, not counted.
//
//   bench_capture [--seconds S] [--scenario standard|FILE] [--camera ID]
//
// Exits 1 when a source delivered no tracks; 2 on bad arguments.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include <opencv2/core/utility.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/tracks2d.pb.h"
#include "support/process.hpp"
#include "support/rtsp_fixture.hpp"

using namespace panoptes;
using namespace std::chrono_literals;

namespace {

constexpr std::uint32_t kDomain = 79;

std::string bin(const std::string& name) { return std::string(BIN_DIR) + "/" + name; }

struct Figures {
  std::string source;
  bool ran = false;
  std::string why;  // when it did not
  double fps_in = 0;        // tracks per second at this process
  std::uint64_t drops = 0;  // the tracker's frame drops (sequence gaps and queue overflows) while measured
  double p50_ms = 0, p99_ms = 0;
  double camera_cpu = 0, tracker_cpu = 0;  // mean % of one core
};

// What the bench's participant hears while measuring.
struct Listener {
  std::mutex mu;
  bool measuring = false;
  std::vector<double> latency_ms;
  std::uint64_t tracks = 0;
  std::vector<double> camera_cpu, tracker_cpu;
  std::uint64_t tracker_drops_first = 0, tracker_drops_last = 0;
  bool have_drops = false;
};

// Drops the tracker counted on its frames subscription.
std::uint64_t frameDrops(const msg::NodeStatus& s) {
  std::uint64_t d = 0;
  for (const auto& t : s.topics())
    if (t.direction() == "sub") d += t.drops();
  return d;
}

Figures measure(const std::string& source, const std::string& dir, const std::string& camera_source, double seconds,
                const std::string& camera) {
  Figures f;
  f.source = source;
  const std::string site = dir + "/site-" + source + ".pbtxt";
  std::ofstream(site) << "require_calibration: false\ncameras { id: \"" << camera << "\" " << camera_source << " }\n";
  // The built-in loopback profile, a partition of this run's own.
  const std::string partition = "bench-capture-" + std::to_string(getpid()) + "-" + source;
  bus::ParticipantOptions o;
  o.vendor = bus::Vendor::FastDds;
  o.domain_id = kDomain;
  o.partition = partition;
  auto participant = bus::Participant::open(o);
  Listener l;
  bus::Subscriber<msg::Tracks2D> tracks(*participant, bus::Topic::Tracks2D, [&](bus::Sample<msg::Tracks2D>&& s) {
    const double ms = static_cast<double>(s.info.receive_ns - s.msg.capture_time_ns()) / 1e6;
    std::lock_guard lock(l.mu);
    if (!l.measuring) return;
    ++l.tracks;
    l.latency_ms.push_back(ms);
  });
  bus::Subscriber<msg::NodeStatus> status(*participant, bus::Topic::Status, [&](bus::Sample<msg::NodeStatus>&& s) {
    std::lock_guard lock(l.mu);
    if (!l.measuring || s.msg.state() == msg::STOPPING) return;
    if (s.msg.role() == "camera") l.camera_cpu.push_back(s.msg.cpu_percent());
    if (s.msg.role() == "tracker") {
      l.tracker_cpu.push_back(s.msg.cpu_percent());
      const std::uint64_t d = frameDrops(s.msg);
      if (!l.have_drops) l.tracker_drops_first = d;
      l.tracker_drops_last = d;
      l.have_drops = true;
    }
  });
  const std::vector<std::string> common = {"--config", site, "--camera", camera, "--domain",
                                           std::to_string(kDomain), "--partition", partition,
                                           "--log-level", "warn"};
  auto args = [&](const std::string& exe, const std::string& vendor) {
    std::vector<std::string> a = {bin(exe)};
    a.insert(a.end(), common.begin(), common.end());
    a.insert(a.end(), {"--dds", vendor});
    return a;
  };
  panoptes::testing::Process tracker(args("tracker_node", "fastdds"), {}, dir + "/tracker-" + source + ".log");
  panoptes::testing::Process cam(args("camera_node", "cyclonedds"), {}, dir + "/camera-" + source + ".log");
  // Warm-up: discovery, the tracker's background model, the first statuses.
  std::this_thread::sleep_for(4s);
  {
    std::lock_guard lock(l.mu);
    l.measuring = true;
  }
  const Nanos t0 = steadyNs();
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<long>(seconds * 1000)));
  {
    std::lock_guard lock(l.mu);
    l.measuring = false;
    const double dt = toSeconds(steadyNs() - t0);
    f.fps_in = static_cast<double>(l.tracks) / dt;
    f.drops = l.tracker_drops_last - l.tracker_drops_first;
    if (!l.latency_ms.empty()) {
      f.p50_ms = percentile(l.latency_ms, 50);
      f.p99_ms = percentile(l.latency_ms, 99);
    }
    auto mean = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x;
      return v.empty() ? 0.0 : s / static_cast<double>(v.size());
    };
    f.camera_cpu = mean(l.camera_cpu);
    f.tracker_cpu = mean(l.tracker_cpu);
    f.ran = l.tracks > 0;
  }
  cam.signal(SIGTERM);
  tracker.signal(SIGTERM);
  cam.wait(5s);
  tracker.wait(5s);
  if (!f.ran) f.why = "no tracks arrived; logs in " + dir;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags("bench_capture", "An RTSP camera through camera_node to the tracker, beside a file source (same run).");
  flags.option("seconds", "S", "measuring time per source", "20")
      .option("scenario", "NAME", "standard or a scenario file (deploy/scenarios/)", "standard")
      .option("camera", "ID", "the scenario camera whose video is served (default: the first)", "");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  const auto seconds = flags.getDouble("seconds", std::cerr);
  if (!seconds || *seconds <= 0) {
    std::cerr << "bench_capture: --seconds must be a positive number\n";
    return 2;
  }
  std::string error;
  const auto scenario = sim::scenarioFrom(flags.get("scenario"), &error);
  if (!scenario) {
    std::cerr << error;
    return 2;
  }
  auto world = sim::World::create(*scenario, &error);
  if (!world) {
    std::cerr << "bench_capture: scenario '" << flags.get("scenario") << "': " << error << "\n";
    return 2;
  }
  const config::Site& site = world->site();
  std::string camera = flags.get("camera");
  if (camera.empty()) camera = site.cameras(0).id();
  const auto index = world->cameraIndex(camera);
  if (!index) {
    std::cerr << "bench_capture: scenario '" << scenario->name() << "' has no camera '" << camera << "'\n";
    return 2;
  }

  const std::string dir = std::filesystem::temp_directory_path() / ("bench-capture-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  // The video both sources play: the camera's view, rendered once. Long
  // enough not to loop within a measurement (at most the scenario).
  cv::setNumThreads(1);
  const double fps = world->fps();
  const int frames = std::min(world->frameCount(), static_cast<int>((*seconds + 6) * fps));
  const std::string clip = dir + "/clip.avi";
  cv::Size size;
  {
    cv::Mat frame;
    world->render(*index, 0, frame);
    size = frame.size();
    cv::VideoWriter w(clip, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size);
    if (!w.isOpened()) {
      std::cerr << "bench_capture: cannot write " << clip << "\n";
      return 1;
    }
    for (int i = 0; i < frames; ++i) {
      world->render(*index, i, frame);
      w.write(frame);
    }
  }
  std::printf("bench_capture: scenario '%s' camera %s, %dx%d at %.0f fps, %.0f s per source after a 4 s warm-up\n",
              scenario->name().c_str(), camera.c_str(), size.width, size.height, fps, *seconds);

  std::vector<Figures> all;
  all.push_back(measure("file", dir, "file { path: \"" + clip + "\" loop: true realtime: true }", *seconds, camera));

  // The RTSP server, serving the same video as H.264.
  Figures rtsp;
  rtsp.source = "rtsp";
  if (!std::filesystem::exists(bin("panoptes_test_rtsp"))) {
    rtsp.why = "skipped: panoptes_test_rtsp not built (needs gst-rtsp-server: deploy/setup.sh --tests)";
  } else {
    const std::string log = dir + "/rtsp-server.log";
    panoptes::testing::RtspServer server(bin("panoptes_test_rtsp"), log, {"--file", clip, "--fps", std::to_string(fps)});
    if (!server.port()) {
      rtsp.why = "the RTSP server did not start; see " + log;
    } else {
      rtsp = measure("rtsp", dir,
                     "capture { url: \"rtsp://127.0.0.1:" + std::to_string(server.port()) + "/stream\" frozen_after_s: 0 }",
                     *seconds, camera);
    }
    server.stop();
  }
  all.push_back(rtsp);

  std::printf("%-6s %9s %7s %9s %9s %12s %13s\n", "source", "tracks/s", "drops", "p50 ms", "p99 ms", "camera CPU %",
              "tracker CPU %");
  bool ok = true;
  for (const auto& f : all) {
    if (!f.ran) {
      std::printf("%-6s %s\n", f.source.c_str(), f.why.c_str());
      ok = ok && f.why.rfind("skipped", 0) == 0;
      continue;
    }
    std::printf("%-6s %9.1f %7llu %9.1f %9.1f %12.1f %13.1f\n", f.source.c_str(), f.fps_in,
                static_cast<unsigned long long>(f.drops), f.p50_ms, f.p99_ms, f.camera_cpu, f.tracker_cpu);
  }
  if (all[0].ran && all[1].ran) {
    auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
    std::printf("rtsp / file: tracks/s %.2f, p50 %.2f, p99 %.2f, camera CPU %.2f, tracker CPU %.2f\n",
                ratio(all[1].fps_in, all[0].fps_in), ratio(all[1].p50_ms, all[0].p50_ms),
                ratio(all[1].p99_ms, all[0].p99_ms), ratio(all[1].camera_cpu, all[0].camera_cpu),
                ratio(all[1].tracker_cpu, all[0].tracker_cpu));
  }
  if (ok) std::filesystem::remove_all(dir);
  return ok ? 0 : 1;
}
