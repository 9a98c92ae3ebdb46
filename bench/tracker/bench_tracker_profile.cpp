// bench_tracker_profile: where a tracker node's time goes per frame. The
// node's adapter (tracker_node/node, the code tracker_node runs) in this
// process on its own participant, fed the standard scenario's cam1 frames
// by a camera participant of another vendor (as deployed: cameras on
// Cyclone DDS, trackers on Fast DDS), both on the built-in loopback
// profiles in a partition of their own. Frames are rendered and encoded
// before the run, then published at --fps with the capture time of their
// sending. Prints the node's own stage timers (TrackerNode::profile: bus
// hop, parse, queue, cv::Mat, tracking, publish, drawing, video encoding,
// and --record's work in its own thread)
// as mean/p50/p99 microseconds and share of the frame time, beside the
// baseline of the same run: the core alone (Tracker::update on the same
// frames in this process, no bus, no node).
//
//   bench_tracker_profile [--frames N] [--warmup N] [--fps F] [--annotate] [--record]
//                         [--encoding bgr8|jpeg] [--quality Q]
//                         [--camera-dds cyclone|fastdds] [--tracker-dds fastdds|cyclone]
// Exits 1 when no frame came through the node, or with --record when the
// recording cannot be read back whole.
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <thread>

#include <google/protobuf/text_format.h>
#include <opencv2/core/utility.hpp>

#include "node/tracker_node.hpp"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/frame_codec.hpp"
#include "panoptes/common/recording.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/tracker/geometry.hpp"

using namespace panoptes;

namespace {

struct Options {
  int frames = 300, warmup = 30;
  double fps = 15;
  bool annotate = false;
  bool record = false;
  msg::Encoding encoding = msg::BGR8;
  int quality = 85;
  bus::Vendor camera_dds = bus::Vendor::CycloneDds, tracker_dds = bus::Vendor::FastDds;
};

std::optional<Options> parse(int argc, char** argv) {
  Flags flags("bench_tracker_profile", "Where a tracker node's time goes per frame, beside the core alone.");
  flags.option("frames", "N", "frames profiled", "300")
      .option("warmup", "N", "frames sent first and not profiled (the core's set-up, discovery)", "30")
      .option("fps", "F", "frames per second sent (the camera's rate)", "15")
      .flag("annotate", "the node writes the annotated video (--annotate of tracker_node)")
      .flag("record", "the node records the camera (--record of tracker_node: JPEG frames with their tracks)")
      .option("encoding", "E", "frames as bgr8 or jpeg", "bgr8")
      .option("quality", "Q", "JPEG quality 1..100", "85")
      .option("camera-dds", "V", "the camera participant's vendor", "cyclonedds")
      .option("tracker-dds", "V", "the tracker participant's vendor", "fastdds");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: std::exit(0);
    case Flags::Outcome::Error: return std::nullopt;
    case Flags::Outcome::Ok: break;
  }
  Options o;
  const auto frames = flags.getInt("frames", std::cerr), warmup = flags.getInt("warmup", std::cerr),
             quality = flags.getInt("quality", std::cerr);
  const auto fps = flags.getDouble("fps", std::cerr);
  const auto camera = bus::parseVendor(flags.get("camera-dds")), tracker = bus::parseVendor(flags.get("tracker-dds"));
  const std::string encoding = flags.get("encoding");
  if (!frames || *frames < 1 || !warmup || *warmup < 0 || !quality || *quality < 1 || *quality > 100 || !fps ||
      !(*fps > 0 && *fps <= 1000) || !camera || !tracker || (encoding != "bgr8" && encoding != "jpeg")) {
    std::cerr << "bench_tracker_profile: --frames >= 1, --warmup >= 0, --fps within (0, 1000], --quality 1..100, "
                 "--encoding bgr8|jpeg, --camera-dds/--tracker-dds fastdds|cyclonedds\n";
    return std::nullopt;
  }
  o.frames = static_cast<int>(*frames);
  o.warmup = static_cast<int>(*warmup);
  o.quality = static_cast<int>(*quality);
  o.fps = *fps;
  o.annotate = flags.isSet("annotate");
  o.record = flags.isSet("record");
  o.encoding = encoding == "jpeg" ? msg::JPEG : msg::BGR8;
  o.camera_dds = *camera;
  o.tracker_dds = *tracker;
  return o;
}

std::unique_ptr<bus::Participant> open(bus::Vendor vendor, const std::string& partition) {
  bus::ParticipantOptions o;  // no profile: the built-in loopback one
  o.vendor = vendor;
  o.domain_id = 78;
  o.partition = partition;
  return bus::Participant::open(o);
}

}  // namespace

int main(int argc, char** argv) {
  const auto o = parse(argc, argv);
  if (!o) return 2;
  // Before any thread: the node's context needs the stop signal; a ^C
  // ends the run early.
  ShutdownSignal& shutdown = ShutdownSignal::install();

  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  if (!world) {
    std::cerr << error << "\n";
    return 1;
  }
  const config::Site& site = world->site();
  const config::Camera& camera = site.cameras(0);
  const int total = o->warmup + o->frames;

  // The frames, rendered and encoded once, and the raw images for the core.
  std::vector<cv::Mat> images(static_cast<std::size_t>(total));
  std::vector<msg::Frame> frames(static_cast<std::size_t>(total));
  std::size_t bytes = 0;
  for (int k = 0; k < total; ++k) {
    auto& f = frames[static_cast<std::size_t>(k)];
    world->render(0, k % world->frameCount(), images[static_cast<std::size_t>(k)]);
    if (!encodeFrame(images[static_cast<std::size_t>(k)], o->encoding, o->quality, &f, &error)) {
      std::cerr << "frame " << k << ": " << error << "\n";
      return 1;
    }
    f.set_camera_id(camera.id());
    f.set_seq(static_cast<std::uint64_t>(k + 1));
    f.set_nominal_fps(o->fps);
    bytes += f.data().size();
  }

  // Baseline of the same run: the core alone on the same frames, with the
  // settings the node gets from the site (one OpenCV thread, as the node).
  cv::setNumThreads(1);
  const config::TrackerConfig tracker_config = config::trackerFor(site, camera);
  StageProfile core({"core"});
  {
    auto made = tracker::Tracker::create(
        tracker_config, {},
        tracker::personSizeFrom(world->cameras()[0], tracker_config.person_height_m(), tracker_config.person_width_m()));
    if (!made) {
      std::cerr << made.error().str() << "\n";
      return 1;
    }
    for (int k = 0; k < total; ++k) {
      const Nanos t0 = steadyNs();
      made.value().update(images[static_cast<std::size_t>(k)], frameTimeNs(world->startTimeNs(), k, o->fps));
      if (k >= o->warmup) core.add(0, steadyNs() - t0);
    }
  }

  const std::string dir = std::filesystem::temp_directory_path() / ("bench-tracker-profile-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  // The node's site says how the camera sends its frames: the node takes
  // only frames of that encoding.
  config::Site node_site = site;
  node_site.mutable_cameras(0)->set_encoding(o->encoding == msg::JPEG ? config::FRAME_JPEG : config::FRAME_BGR8);
  std::string text;
  google::protobuf::TextFormat::PrintToString(node_site, &text);
  std::ofstream(dir + "/site.pbtxt") << text;

  const std::string partition = "bench-tracker-profile-" + std::to_string(getpid());
  auto camera_participant = open(o->camera_dds, partition);
  auto tracker_participant = open(o->tracker_dds, partition);
  Flags node_flags("tracker_node", "");
  tracker_node::addFlags(node_flags);
  std::vector<std::string> args = {"tracker_node"};
  if (o->annotate) args.insert(args.end(), {"--annotate", dir + "/annotated.avi"});
  if (o->record) args.insert(args.end(), {"--record", dir + "/cam.rec"});
  std::vector<const char*> argv_node;
  for (const auto& a : args) argv_node.push_back(a.c_str());
  std::ostringstream flag_err;
  if (node_flags.parse(static_cast<int>(argv_node.size()), argv_node.data(), flag_err, flag_err) != Flags::Outcome::Ok) {
    std::cerr << flag_err.str();
    return 1;
  }
  NodeContext ctx{"tracker", "tracker-" + camera.id(), camera.id(), config::loadSiteOrThrow(dir + "/site.pbtxt"),
                  *tracker_participant, shutdown, node_flags};
  auto node = std::make_unique<tracker_node::TrackerNode>(ctx);
  node->start();

  bus::Publisher<msg::Frame> pub(*camera_participant, bus::Topic::Frames, camera.id());
  std::atomic<std::uint64_t> answered{0};
  bus::Subscriber<msg::Tracks2D> tracks(*camera_participant, bus::Topic::Tracks2D,
                                        [&](bus::Sample<msg::Tracks2D>&&) { ++answered; });
  const Nanos deadline = steadyNs() + 20 * kNsPerSecond;
  while ((pub.matchedReaders() == 0 || tracks.matchedWriters() == 0) && steadyNs() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));

  const Nanos period = fromSeconds(1.0 / o->fps);
  Nanos next = steadyNs();
  for (int k = 0; k < total && !shutdown.stopRequested(); ++k) {
    if (k == o->warmup) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last warm-up frame through
      msg::NodeStatus discard;
      node->fillStatus(discard);  // restarts the node's stage figures
    }
    std::this_thread::sleep_for(std::chrono::nanoseconds(std::max<Nanos>(0, next - steadyNs())));
    next += period;
    auto& f = frames[static_cast<std::size_t>(k)];
    f.set_capture_time_ns(wallNs());
    pub.publish(f, camera.id(), f.capture_time_ns());
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the last frames through
  const auto figures = node->profile();
  node->stop();
  node.reset();
  // The recording, read back: every frame the node tracked is in it.
  std::uint64_t recorded = 0, recorded_bytes = 0;
  std::string record_problem;
  if (o->record) {
    auto reader = RecordingReader::open(dir + "/cam.rec", &record_problem);
    while (reader && reader->next()) ++recorded;
    if (reader && !reader->problems().empty()) record_problem = reader->problems();
    std::error_code ec;
    recorded_bytes = std::filesystem::file_size(dir + "/cam.rec", ec);
  }
  std::filesystem::remove_all(dir);

  const auto& frame = figures[tracker_node::TrackerNode::kFrame];
  const auto baseline = core.figures().front();
  std::printf("bench_tracker_profile: standard scenario %s, 640x480 %s%s, %d frames at %.0f fps (after %d warm-up), "
              "%s -> %s, annotate %s, record %s\n",
              camera.id().c_str(), o->encoding == msg::JPEG ? "JPEG q" : "BGR8",
              o->encoding == msg::JPEG ? std::to_string(o->quality).c_str() : "", o->frames, o->fps, o->warmup,
              std::string(bus::vendorName(o->camera_dds)).c_str(), std::string(bus::vendorName(o->tracker_dds)).c_str(),
              o->annotate ? "on" : "off", o->record ? "on" : "off");
  std::printf("frame data %.0f B mean; %llu Tracks2D answered of %d frames sent\n",
              static_cast<double>(bytes) / total, static_cast<unsigned long long>(answered.load()), total);
  // "work": the stages this process spends CPU on for the frame (parse,
  // then the node's thread); the bus hop and the queue are waits.
  auto isWork = [](const std::string& name) { return name != "receive" && name != "queue" && name != "frame"; };
  double work = 0;
  for (const auto& f : figures)
    if (isWork(f.name)) work += f.mean_us;
  std::printf("%-10s %7s %10s %10s %10s %9s %8s\n", "stage", "frames", "mean us", "p50 us", "p99 us", "of frame",
              "of work");
  for (const auto& f : figures) {
    if (f.count == 0) continue;
    std::printf("%-10s %7zu %10.1f %10.1f %10.1f %8.1f%%", f.name.c_str(), f.count, f.mean_us, f.p50_us, f.p99_us,
                frame.mean_us > 0 ? 100 * f.mean_us / frame.mean_us : 0);
    if (isWork(f.name) && work > 0) std::printf(" %7.1f%%", 100 * f.mean_us / work);
    std::printf("\n");
  }
  std::printf("%-10s %7zu %10.1f %10.1f %10.1f   (baseline: Tracker::update alone, same frames, this run)\n",
              "core alone", baseline.count, baseline.mean_us, baseline.p50_us, baseline.p99_us);
  const double track = figures[tracker_node::TrackerNode::kTrack].mean_us;
  std::printf("node work (parse + decode .. encode) %.1f us = %.2fx the core alone; track stage %.2fx the core alone\n",
              work, baseline.mean_us > 0 ? work / baseline.mean_us : 0, baseline.mean_us > 0 ? track / baseline.mean_us : 0);
  if (o->record) {
    const double rec = figures[tracker_node::TrackerNode::kRecord].mean_us;
    std::printf("recording: %llu frame(s), %.0f B a frame on disk; record stage %.2fx the track stage\n",
                static_cast<unsigned long long>(recorded), recorded ? static_cast<double>(recorded_bytes) / recorded : 0.0,
                track > 0 ? rec / track : 0);
  }
  if (frame.count == 0) {
    std::fprintf(stderr, "no frame came through the node\n");
    return 1;
  }
  if (o->record && (!record_problem.empty() || recorded < answered.load())) {
    std::fprintf(stderr, "the recording holds %llu frame(s) of %llu tracked%s%s\n",
                 static_cast<unsigned long long>(recorded), static_cast<unsigned long long>(answered.load()),
                 record_problem.empty() ? "" : ": ", record_problem.c_str());
    return 1;
  }
  return 0;
}
