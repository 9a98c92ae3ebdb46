#include "tracker_node.hpp"

#include <malloc.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "panoptes/common/frame_codec.hpp"
#include "panoptes/common/frame_gate.hpp"
#include "panoptes/tracker/geometry.hpp"
#include "panoptes/eval/mot.hpp"

namespace panoptes::tracker_node {

using namespace std::chrono_literals;

namespace {

tracker::Tracker makeTracker(const NodeContext& ctx, const config::TrackerConfig& cfg) {
  std::vector<cv::Mat> templates;
  for (const auto& p : cfg.template_images()) {
    const std::string path = ctx.site->resolve(p).string();
    cv::Mat t = cv::imread(path, cv::IMREAD_COLOR);
    if (t.empty()) throw std::runtime_error("tracker.template_images: cannot read image '" + path + "'");
    templates.push_back(std::move(t));
  }
  // A calibrated camera tells the size of a person at each place: people
  // side by side are then split by it (tracker.use_geometry).
  tracker::PersonSize person;
  const config::Camera& camera = *config::findCamera(ctx.site->site, ctx.camera_id);
  if (cfg.use_geometry() && camera.calibration().has_extrinsics()) {
    auto model = geometry::CameraModel::fromCalibration(ctx.camera_id, camera.calibration(), ctx.site->dir);
    if (!model) throw std::runtime_error(model.error().str());
    person = tracker::personSizeFrom(*model, cfg.person_height_m(), cfg.person_width_m());
  } else if (cfg.use_geometry()) {
    spdlog::info("camera '{}' has no extrinsics: blobs are split by tracker.person_aspect", ctx.camera_id);
  }
  auto made = tracker::Tracker::create(cfg, std::move(templates), std::move(person));
  if (!made) throw std::runtime_error("tracker settings of camera '" + ctx.camera_id + "': " + made.error().str());
  return std::move(made.value());
}

config::TrackerConfig trackerConfig(const NodeContext& ctx) {
  if (!ctx.site) throw std::runtime_error("--config is required");
  return config::trackerFor(ctx.site->site, *config::findCamera(ctx.site->site, ctx.camera_id));
}

std::size_t queueSize(const Flags& flags) {
  std::ostringstream err;
  auto n = flags.getInt("queue", err);
  if (!n || *n < 1 || *n > 64) throw std::runtime_error("--queue must be a whole number within 1..64");
  return static_cast<std::size_t>(*n);
}

// OpenCV's worker threads for this process: --threads N, 0 = one per core.
int threadCount(const Flags& flags) {
  std::ostringstream err;
  auto n = flags.getInt("threads", err);
  if (!n || *n < 0 || *n > 64) throw std::runtime_error("--threads must be a whole number within 0..64");
  return static_cast<int>(*n);
}

// --trim-after S, --trim-every S: 0 = never.
double trimSeconds(const Flags& flags, const std::string& flag) {
  std::ostringstream err;
  auto s = flags.getDouble(flag, err);
  if (!s || !(*s >= 0) || *s > 3600) throw std::runtime_error("--" + flag + " must be seconds within 0..3600");
  return *s;
}

int recordQuality(const Flags& flags) {
  std::ostringstream err;
  auto q = flags.getInt("record-quality", err);
  if (!q || *q < 1 || *q > 100) throw std::runtime_error("--record-quality must be a whole number within 1..100");
  return static_cast<int>(*q);
}

double motCoastSeconds(const Flags& flags) {
  std::ostringstream err;
  auto s = flags.getDouble("mot-coast", err);
  if (!s || !(*s >= 0) || *s > 3600) throw std::runtime_error("--mot-coast must be seconds within 0..3600");
  return *s;
}

// Large blocks (the core's models, 921,600-byte images and their float
// copies) stay in the heap once freed instead of going back to the system:
// glibc maps each new block of more than 128 kB afresh and unmaps it on
// free, and touching fresh pages is what made a tracker's first frame slow
// (first update 200-340 ms in bench_e2e, 75-120 ms with this; alone 78 ms
// and 27 ms). 32 MB is glibc's largest mmap threshold; memory the tracker
// once needed is kept (trim threshold 512 MB).
// After a backlog (frames waiting in the queue, each one 921,600 bytes
// raw) that memory would stay as well, and the tracker's RSS would be the
// high-water mark of its worst burst: run() trims the heap once the queue
// has stayed short for --trim-after seconds (10) after one, and every
// --trim-every seconds (60) while it is short (HeapTrim).
// A trim gives back the top of the main arena only, not of the arenas
// glibc makes for other threads, where the middleware's threads decode
// the frames that queue up (bench_soak: heap in use flat at 23 MiB, free
// heap 4 -> 10 MiB across load peaks, trims or not). So the tracker keeps
// one arena, set before any thread starts (kOneArena, below).
void keepFreedMemory() {
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1 || mallopt(M_TRIM_THRESHOLD, 512 << 20) != 1)
    spdlog::warn("mallopt refused the mmap/trim thresholds; the first frames may be slow");
}

// One malloc arena for the whole process, set before main() and so before
// any thread (the middleware's included) has made one of its own.
[[maybe_unused]] const bool kOneArena = mallopt(M_ARENA_MAX, 1) == 1;

}  // namespace

// --queue 8 (533 ms at 15 fps): the core's first frame sets up its models
// and took 200-340 ms in bench_e2e (4 trackers and 4 cameras starting their
// first frames at once on 2 shared cores), 75-120 ms with keepFreedMemory;
// frames waited up to 400 ms behind it, and a queue of 4 (267 ms) dropped
// 3-9 per tracker.
void addFlags(Flags& flags) {
  flags.option("record", "FILE",
              "record this camera to FILE: each frame as JPEG (a JPEG frame as it came, a raw one encoded once, in a "
              "thread of its own) with its tracks; `panoptes_report annotate` draws the annotated video from it")
      .option("record-quality", "Q", "JPEG quality (1..100) of raw frames in the --record file", "85")
      .option("annotate", "FILE",
              "write an annotated video (boxes, ids, paths) of this camera to FILE (.avi, MJPG), drawn and encoded live "
              "on the tracking path (costs more than the tracking; --record does not)")
      .option("mot", "FILE", "write this camera's tracks as a MOTChallenge result file (the boxes measured in each frame)")
      .option("mot-coast", "S",
              "also write coasting tracks' predicted boxes to the --mot file, for up to S seconds after their last measurement",
              "0")
      .option("queue", "N", "frames waiting to be processed; when full the oldest is dropped and counted", "8")
      .option("trim-after", "S",
              "after a backlog of frames, give the heap they took back to the system once the queue has stayed short "
              "for S seconds (0: never, and no --trim-every either; the RSS then stays at the worst burst's)",
              "10")
      .option("trim-every", "S",
              "and, whatever the load, give the heap's free memory back every S seconds while the queue is short (0: "
              "only after a backlog)",
              "60")
      .option("threads", "N", "OpenCV worker threads (0: one per core); a tracker per camera already keeps the cores busy",
              "1");
}

TrackerNode::TrackerNode(NodeContext& ctx)
    : ctx_(ctx),
      camera_id_(ctx.camera_id),
      config_(trackerConfig(ctx)),
      tracker_(makeTracker(ctx, config_)),
      // Only this camera's channel crosses the bus to us; the key filter
      // stays as a defence (a writer on the channel under another key).
      frames_(ctx.participant, bus::Topic::Frames, {}, queueSize(ctx.flags), bus::Channels::one(camera_id_)),
      tracks_pub_(ctx.participant, bus::Topic::Tracks2D),
      stages_({"receive", "parse", "queue", "decode", "track", "publish", "mot", "draw", "encode", "frame", "record"}) {
  frames_.setKeyFilter(camera_id_);
  // A frame of another encoding or size than the camera's is refused before
  // it takes a place in the queue (a rogue's 8K frames would otherwise hold
  // 100 MB each there), and so is one naming another camera, one stamped
  // ahead of this host's clock (it would be handed on to fusion as if it
  // were now) or one of another writer than the camera node's while that
  // one is alive (FrameGate): counted as malformed, and by reason in the
  // status (refused.frames_*).
  gate_ = std::make_shared<FrameGate>(*ctx.site, std::vector<std::string>{camera_id_});
  frames_.setWriterCheck([gate = gate_](const msg::Frame& f, std::string_view key, std::uint64_t writer) {
    return gate->admit(f, key, writer, wallNs(), steadyNs());
  });
  // One thread by default: with a tracker per camera on a host, each one's
  // OpenCV pool competes with the others' for the same cores (bench_e2e:
  // 4 trackers and 4 cameras on 2 cores; with a pool each, 80-83 % of a
  // core in all, with one thread 69-74 %, and a frame still takes 1-10 ms).
  // (setNumThreads(0) is "no threads" in OpenCV, so --threads 0 asks for
  // its default instead.)
  const int threads = threadCount(ctx.flags);
  cv::setNumThreads(threads == 0 ? -1 : threads);
  keepFreedMemory();
  if (const double after = trimSeconds(ctx.flags, "trim-after"); after > 0)
    heap_trim_.emplace(HeapTrim::Options{3, fromSeconds(after), fromSeconds(trimSeconds(ctx.flags, "trim-every"))});
  if (const std::string mot = ctx.flags.get("mot"); !mot.empty()) {
    mot_.open(mot);
    if (!mot_) throw std::runtime_error("--mot: cannot write '" + mot + "'");
    mot_coast_s_ = motCoastSeconds(ctx.flags);
  }
  annotate_path_ = ctx.flags.get("annotate");
  overlay_ = TrackOverlay(static_cast<std::size_t>(std::max(0, config_.max_path())));
  if (const std::string record = ctx.flags.get("record"); !record.empty()) {
    FrameRecorder::Options o;
    o.path = record;
    o.camera_id = camera_id_;
    o.jpeg_quality = recordQuality(ctx.flags);
    o.on_recorded = [this](Nanos took) {
      std::lock_guard lock(mutex_);
      stages_.add(kRecord, took);
    };
    std::string error;
    recorder_ = FrameRecorder::start(std::move(o), &error);
    if (!recorder_) throw std::runtime_error("--record: " + error);
  }
}

TrackerNode::~TrackerNode() { stop(); }

void TrackerNode::start() {
  thread_ = std::thread([this] { run(); });
}

void TrackerNode::stop() {
  stop_ = true;
  frames_.close();
  if (thread_.joinable()) thread_.join();
  if (video_) video_->release();
  recorder_.reset();  // writes what is queued
}

void TrackerNode::run() {
  while (!stop_) {
    auto frame = frames_.wait(100ms);
    // Between frames, once a backlog has drained and every --trim-every s:
    // the heap kept for speed (keepFreedMemory) gives back what it holds
    // free (what the frames that waited took).
    if (heap_trim_ && heap_trim_->observe(frames_.queued(), steadyNs()) && trimFreedHeap()) ++heap_trims_;
    if (!frame || stop_) continue;
    process(*frame);
  }
}

void TrackerNode::process(bus::Sample<msg::Frame>& s) {
  const Nanos t0 = steadyNs();
  {
    std::lock_guard lock(mutex_);
    in_rate_.tick(t0);
    last_frame_wall_ns_ = wallNs();
  }
  // Each stage's time, kept once the frame is through (below).
  Nanos took[kFrame + 1] = {};
  took[kReceive] = s.info.receive_ns - s.info.sent_ns;
  took[kParse] = s.info.parse_ns;
  took[kQueue] = t0 - s.info.queued_steady_ns;
  std::string error;
  cv::Mat image = decodeFrame(s.msg, &error);
  Nanos t = steadyNs();
  took[kDecode] = t - t0;
  if (image.empty()) {
    std::lock_guard lock(mutex_);
    ++decode_errors_;
    last_error_ = "frame " + std::to_string(s.msg.seq()) + ": " + error;
    return;
  }
  const tracker::Tracks tracks = tracker_.update(image, s.msg.capture_time_ns());
  const Nanos tracked = steadyNs();
  took[kTrack] = tracked - t;

  msg::Tracks2D out;
  out.set_camera_id(camera_id_);
  out.set_frame_seq(s.msg.seq());
  out.set_capture_time_ns(s.msg.capture_time_ns());
  out.set_width(s.msg.width());
  out.set_height(s.msg.height());
  out.set_tracker_id(ctx_.node_id);
  out.set_same_picture_frames(repeats_.observe(s.msg));
  std::size_t live = 0;
  for (const auto& tr : tracks) {
    auto* m = out.add_tracks();
    m->set_id(tr.id);
    m->mutable_box()->set_x(tr.box.x);
    m->mutable_box()->set_y(tr.box.y);
    m->mutable_box()->set_w(tr.box.width);
    m->mutable_box()->set_h(tr.box.height);
    m->mutable_foot()->set_x(tr.foot.x);
    m->mutable_foot()->set_y(tr.foot.y);
    m->set_score(tr.score);
    m->mutable_velocity()->set_x(tr.velocity.x);
    m->mutable_velocity()->set_y(tr.velocity.y);
    // Same numbers on both sides (track.hpp).
    m->set_state(static_cast<msg::TrackState>(tr.state));
    m->set_method(static_cast<msg::MatchMethod>(tr.method));
    m->set_hits(tr.hits);
    m->set_age(tr.age);
    m->set_coast_s(tr.coast_s);
    if (appearance::usable(tr.look)) {
      auto* look = m->mutable_appearance();
      look->mutable_upper()->Assign(tr.look.upper.begin(), tr.look.upper.end());
      look->mutable_lower()->Assign(tr.look.lower.begin(), tr.look.lower.end());
      look->set_weight(tr.look.weight);
    }
    if (tr.state != tracker::TrackState::kDeleted) ++live;
  }
  const Nanos t1 = steadyNs();
  out.set_processing_ns(t1 - t0);
  tracks_pub_.publish(out, camera_id_, s.msg.capture_time_ns());
  t = steadyNs();
  took[kPublish] = t - tracked;

  if (mot_.is_open()) {
    for (const auto& tr : tracks)
      if (tracker::inResults(tr, mot_coast_s_))
        mot_ << eval::motResultLine(static_cast<int>(s.msg.seq()), tr.id, tr.box, tr.score) << '\n';
    const Nanos now = steadyNs();
    took[kMot] = now - t;
    t = now;
  }
  if (!annotate_path_.empty()) annotate(image, out, took);
  took[kFrame] = wallNs() - s.info.sent_ns;
  // The frame's bytes go to the recorder (`image` may point into them and
  // is not used after this).
  if (recorder_) recorder_->push(std::move(s.msg), out, s.info.receive_ns);

  std::lock_guard lock(mutex_);
  out_rate_.tick(t1);
  processing_ms_.add(toMs(t1 - t0));
  latency_ms_.add(toMs(wallNs() - out.capture_time_ns()));
  live_tracks_ = live;
  for (std::size_t i = 0; i <= kFrame; ++i)
    if ((i != kMot || mot_.is_open()) && ((i != kDraw && i != kEncode) || video_)) stages_.add(i, took[i]);
}

// Draws on the frame itself: the sample is this thread's, the core reads a
// frame only during its update (tracker.hpp) and the tracks are out, so a
// copy of 921,600 bytes a frame bought nothing. A gray frame is converted
// into a canvas kept from frame to frame, and so is a raw frame that also
// goes to the recorder (which keeps frames as they came).
void TrackerNode::annotate(cv::Mat& image, const msg::Tracks2D& tracks, Nanos* took) {
  const Nanos t0 = steadyNs();
  cv::Mat canvas = image;
  if (image.channels() == 1) {
    cv::cvtColor(image, canvas_, cv::COLOR_GRAY2BGR);
    canvas = canvas_;
  } else if (recorder_) {
    image.copyTo(canvas_);
    canvas = canvas_;
  }
  if (!video_) {
    video_ = std::make_unique<cv::VideoWriter>(annotate_path_, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 15.0,
                                               canvas.size());
    if (!video_->isOpened()) {
      spdlog::error("--annotate: cannot write '{}'; annotation off", annotate_path_);
      annotate_path_.clear();
      video_.reset();
      return;
    }
  }
  overlay_.draw(canvas, tracks);
  const Nanos drawn = steadyNs();
  video_->write(canvas);
  took[kDraw] = drawn - t0;
  took[kEncode] = steadyNs() - drawn;
}

std::vector<StageProfile::Figures> TrackerNode::profile() const {
  std::lock_guard lock(mutex_);
  return stages_.figures();
}

void TrackerNode::fillStatus(msg::NodeStatus& status) {
  const Nanos now = steadyNs();
  auto fs = frames_.stats();
  std::lock_guard lock(mutex_);
  status.set_camera_id(camera_id_);
  const double in_hz = in_rate_.rate(now), out_hz = out_rate_.rate(now);
  addTopicCounters(status, bus::Topic::Frames, fs, in_hz);
  addTopicCounters(status, bus::Topic::Tracks2D, tracks_pub_.published(), out_hz);
  status.set_latency_p50_ms(latency_ms_.percentile(50));
  status.set_latency_p99_ms(latency_ms_.percentile(99));
  auto& m = *status.mutable_metrics();
  m["fps"] = out_hz;
  m["tracks"] = static_cast<double>(live_tracks_);
  m["processing_p50_ms"] = processing_ms_.percentile(50);
  m["processing_p99_ms"] = processing_ms_.percentile(99);
  m["dropped_frames"] = static_cast<double>(fs.overflow);
  m["lost_frames"] = static_cast<double>(fs.drops);
  m["decode_errors"] = static_cast<double>(decode_errors_);
  m["refused_frames"] = static_cast<double>(gate_->refused());
  gate_->addMetrics(m);
  m["heap_trims"] = static_cast<double>(heap_trims_.load());
  // The heap as malloc sees it: held by someone (used) and kept free for
  // reuse (what a trim gives back). RSS beyond both is code, shared memory
  // and the middleware's own maps.
  const struct mallinfo2 heap = mallinfo2();
  m["heap_used_bytes"] = static_cast<double>(heap.uordblks + heap.hblkhd);
  m["heap_free_bytes"] = static_cast<double>(heap.fordblks);
  std::string record_error;
  if (recorder_) {
    const auto r = recorder_->stats();
    m["recorded_frames"] = static_cast<double>(r.recorded);
    m["record_dropped"] = static_cast<double>(r.dropped);
    m["record_errors"] = static_cast<double>(r.errors);
    m["record_bytes"] = static_cast<double>(r.bytes);
    // The recorder thread's share of a core over the period (its CPU time,
    // not the wall time of its frames, which counts waits for a core).
    if (record_cpu_at_ > 0 && now > record_cpu_at_)
      m["record_cpu_percent"] = 100.0 * static_cast<double>(r.cpu_ns - record_cpu_ns_) / static_cast<double>(now - record_cpu_at_);
    record_cpu_ns_ = r.cpu_ns;
    record_cpu_at_ = now;
    if (r.errors > 0) record_error = "recording: " + r.last_error;
  }
  // Per stage of a frame, over the period: stage_<name>_mean_ms, _p99_ms
  // (stages not run, --mot, --annotate or --record off, are left out).
  for (const auto& f : stages_.figures()) {
    if (f.count == 0) continue;
    m["stage_" + f.name + "_mean_ms"] = f.mean_us / 1000;
    m["stage_" + f.name + "_p99_ms"] = f.p99_us / 1000;
  }
  stages_.reset();
  const double silent_s = last_frame_wall_ns_ ? toSeconds(wallNs() - last_frame_wall_ns_) : -1;
  const std::uint64_t dropped_now = fs.overflow - overflow_reported_;
  overflow_reported_ = fs.overflow;
  if (dropped_now > 0) {
    status.set_state(msg::DEGRADED);
    status.set_detail("falling behind: dropped " + std::to_string(dropped_now) + " oldest frame(s) of " + camera_id_ +
                      " in the last period");
  } else if (silent_s < 0 || silent_s > 2.0) {
    status.set_state(msg::DEGRADED);
    status.set_detail(silent_s < 0 ? "no frames from " + camera_id_ + " yet"
                                   : "no frames from " + camera_id_ + " for " + std::to_string(static_cast<int>(silent_s)) + " s");
  } else {
    status.set_state(msg::RUNNING);
    status.set_detail(last_error_.empty() ? record_error : last_error_);
  }
  processing_ms_.reset();
  latency_ms_.reset();
}

}  // namespace panoptes::tracker_node
