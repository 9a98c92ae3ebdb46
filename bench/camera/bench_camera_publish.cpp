// camera_node's publish rate at 640x480: the real executable rendering the
// standard scenario's synthetic source as fast as it can (realtime off),
// frames counted at a subscriber in another process. Printed beside the
// rendering rate of the same scenario measured in this process in the same
// run (the baseline), and their ratio: what the node, encoding and the bus
// add on top of rendering.
//   bench_camera_publish [--seconds S] [--encoding bgr8|jpeg]
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <google/protobuf/text_format.h>
#include <opencv2/core/utility.hpp>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/sim/world.hpp"
#include "support/process.hpp"

using namespace panoptes;

namespace {

double renderRate(const sim::World& world, double seconds) {
  cv::setNumThreads(1);
  cv::Mat frame;
  int n = 0;
  const Nanos end = steadyNs() + fromSeconds(seconds);
  const Nanos t0 = steadyNs();
  while (steadyNs() < end) world.render(0, n++ % world.frameCount(), frame);
  return n / toSeconds(steadyNs() - t0);
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags("bench_camera_publish", "camera_node publish rate at 640x480 beside the synthetic rendering rate.");
  flags.option("seconds", "S", "measuring time per figure", "3").option("encoding", "E", "bgr8 or jpeg", "bgr8");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  const double seconds = flags.getDouble("seconds", std::cerr).value_or(3);
  const std::string encoding = flags.get("encoding");
  const std::string dir = std::filesystem::temp_directory_path() / ("bench-camera-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);

  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  if (!world) {
    std::cerr << error << "\n";
    return 1;
  }
  // The site: the scenario's, camera cam1 rendering as fast as it can.
  config::Site site = world->site();
  for (auto& c : *site.mutable_cameras()) {
    c.mutable_synthetic()->set_realtime(false);
    c.mutable_synthetic()->set_loop(true);
    c.set_encoding(encoding == "jpeg" ? config::FRAME_JPEG : config::FRAME_BGR8);
  }
  std::string text;
  google::protobuf::TextFormat::PrintToString(site, &text);
  std::ofstream(dir + "/site.pbtxt") << text;

  const double render_fps = renderRate(*world, seconds);
  std::printf("bench_camera_publish: 640x480 %s, %.1f s per figure (noisy shared machine: read the ratios)\n",
              encoding.c_str(), seconds);
  std::printf("%-22s %10s %12s %10s\n", "camera -> subscriber", "fps", "render fps", "ratio");
  for (auto [pub, sub] : {std::pair{bus::Vendor::CycloneDds, bus::Vendor::CycloneDds},
                          std::pair{bus::Vendor::FastDds, bus::Vendor::FastDds},
                          std::pair{bus::Vendor::CycloneDds, bus::Vendor::FastDds}}) {
    const std::string partition = "bench-camera-" + std::to_string(getpid());
    bus::ParticipantOptions o;
    o.vendor = sub;
    o.domain_id = 79;
    o.partition = partition;
    auto participant = bus::Participant::open(o);
    std::atomic<std::uint64_t> got{0};
    bus::Subscriber<msg::Frame> frames(*participant, bus::Topic::Frames, [&](bus::Sample<msg::Frame>&&) { ++got; }, 64,
                                       bus::Channels::all());
    testing::Process cam({std::string(BIN_DIR) + "/camera_node", "--config", dir + "/site.pbtxt", "--camera", "cam1",
                          "--dds", std::string(bus::vendorName(pub)), "--domain", "79", "--partition", partition,
                          "--wait-for-subscriber", "10", "--log-level", "warn"},
                         {}, dir + "/camera.log");
    // Measure after the first frames (start-up: World::create, discovery).
    const Nanos deadline = steadyNs() + 20 * kNsPerSecond;
    while (got.load() < 5 && steadyNs() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::uint64_t n0 = got.load();
    const Nanos t0 = steadyNs();
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<long>(seconds * 1000)));
    const double fps = static_cast<double>(got.load() - n0) / toSeconds(steadyNs() - t0);
    cam.signal(SIGTERM);
    cam.wait(std::chrono::seconds(5));
    std::printf("%-10s -> %-9s %10.1f %12.1f %10.2f\n", std::string(bus::vendorName(pub)).c_str(),
                std::string(bus::vendorName(sub)).c_str(), fps, render_fps, render_fps > 0 ? fps / render_fps : 0);
    if (got.load() == 0) {
      std::fprintf(stderr, "no frame arrived; see %s/camera.log\n", dir.c_str());
      return 1;
    }
  }
  std::filesystem::remove_all(dir);
  return 0;
}
