#include "camera_node.hpp"

#include <sstream>

#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "panoptes/common/frame_codec.hpp"

namespace panoptes::camera_node {

namespace {

std::unique_ptr<sources::FrameSource> makeSource(const NodeContext& ctx, const config::Camera& cam) {
  auto made = sources::makeSource(cam, *ctx.site);
  if (!made.ok()) throw std::runtime_error(made.error);
  return std::move(made.source);
}

const config::Camera& cameraOf(const NodeContext& ctx) {
  if (!ctx.site) throw std::runtime_error("--config is required");
  return *config::findCamera(ctx.site->site, ctx.camera_id);
}

double waitSeconds(const Flags& flags) {
  std::ostringstream err;
  const auto s = flags.getDouble("wait-for-subscriber", err);
  if (!s || *s < 0) throw std::runtime_error("--wait-for-subscriber wants a number of seconds >= 0, got '" +
                                             flags.get("wait-for-subscriber") + "'");
  return *s;
}

}  // namespace

void addFlags(Flags& flags) {
  flags.flag("exit-at-end", "exit when the source has no more frames (default: stay up and report it)")
      .option("wait-for-subscriber", "SECONDS",
              "before reading the source, wait up to this long for a frame subscriber (a file's first frames are not lost)", "0");
}

CameraNode::CameraNode(NodeContext& ctx)
    : ctx_(ctx),
      camera_(cameraOf(ctx)),
      source_(makeSource(ctx, camera_)),
      frames_pub_(ctx.participant, bus::Topic::Frames, camera_.id()),  // this camera's channel
      exit_at_end_(ctx.flags.isSet("exit-at-end")),
      wait_subscriber_s_(waitSeconds(ctx.flags)),
      describe_(source_->describe()),
      nominal_fps_(source_->nominalFps()) {
  spdlog::info("source: {} ({} fps)", describe_, nominal_fps_);
}

CameraNode::~CameraNode() { stop(); }

void CameraNode::start() {
  thread_ = std::thread([this] { run(); });
}

void CameraNode::stop() {
  stop_ = true;
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool CameraNode::sleepUntilWall(Nanos wall_ns) {
  const Nanos now = wallNs();
  if (wall_ns <= now) return !stop_;
  std::unique_lock lock(wake_mutex_);
  wake_.wait_for(lock, std::chrono::nanoseconds(std::min<Nanos>(wall_ns - now, 100 * kNsPerMs)),
                 [&] { return stop_.load(); });
  return !stop_;
}

void CameraNode::run() {
  if (wait_subscriber_s_ > 0) {
    const Nanos until = wallNs() + fromSeconds(wait_subscriber_s_);
    while (!stop_ && frames_pub_.matchedReaders() == 0 && wallNs() < until) sleepUntilWall(wallNs() + 10 * kNsPerMs);
  }
  sources::SourceState last_state = sources::SourceState::kOk;
  std::string last_message;
  Nanos last_frame_ns = 0;   // wall clock of the latest frame
  bool outage = false;       // frames stopped (offline) since the latest frame
  while (!stop_) {
    if (auto due = source_->nextDueNs(); due && *due > wallNs()) {
      // Work for the next frame that may be done ahead (a synthetic
      // camera's render), at its time; then the frame leaves when due.
      if (auto at = source_->prepareAtNs(); at && *at < *due) {
        if (*at <= wallNs()) source_->prepare();
        else sleepUntilWall(*at);
        continue;
      }
      sleepUntilWall(*due);
      continue;
    }
    auto frame = source_->next(wallNs());
    const sources::SourceState st = source_->state();
    // Every retry of an offline source is logged (its backoff shows), a
    // frozen one once.
    if (st != last_state || (st == sources::SourceState::kOffline && source_->message() != last_message)) {
      if (st == sources::SourceState::kOk) spdlog::info("source back: {}", source_->describe());
      else spdlog::warn("source {}: {}", sources::toString(st), source_->message());
      last_state = st;
      last_message = source_->message();
    }
    if (st == sources::SourceState::kOffline && last_frame_ns > 0) outage = true;
    {
      std::lock_guard lock(mutex_);
      state_ = st;
      message_ = source_->message();
      reconnects_ = source_->reconnects();
      if (frame) {
        const Nanos now = wallNs();
        if (outage) {
          ++gaps_;
          last_gap_s_ = toSeconds(now - last_frame_ns);
          spdlog::info("frames again after a gap of {:.2f} s (gap {}, reconnect {})", last_gap_s_, gaps_, reconnects_);
        }
        outage = false;
        last_frame_ns = now;
      }
    }
    if (frame) {
      publish(*frame);
      continue;
    }
    if (source_->finished()) {
      if (exit_at_end_) {
        spdlog::info("source finished after {} frame(s); exiting (--exit-at-end)", source_->delivered());
        ctx_.shutdown.requestStop();
        return;
      }
      sleepUntilWall(wallNs() + 200 * kNsPerMs);
    } else if (!source_->nextDueNs()) {
      sleepUntilWall(wallNs() + 5 * kNsPerMs);  // offline without a retry time: poll gently
    }
  }
}

void CameraNode::publish(sources::SourceFrame& f) {
  cv::Mat image = f.bgr;
  if (camera_.resize_width() > 0 && camera_.resize_height() > 0 &&
      (image.cols != static_cast<int>(camera_.resize_width()) || image.rows != static_cast<int>(camera_.resize_height())))
    cv::resize(image, image, cv::Size(static_cast<int>(camera_.resize_width()), static_cast<int>(camera_.resize_height())),
               0, 0, cv::INTER_AREA);
  std::string error;
  frame_.set_camera_id(camera_.id());
  frame_.set_seq(++seq_);
  frame_.set_capture_time_ns(f.capture_time_ns);
  frame_.set_source_index(f.index);
  frame_.set_nominal_fps(f.nominal_fps);
  if (!encodeFrame(image, encodingOf(camera_.encoding()), static_cast<int>(camera_.jpeg_quality()), &frame_, &error)) {
    std::lock_guard lock(mutex_);
    ++encode_errors_;
    --seq_;
    return;
  }
  frames_pub_.publish(frame_, camera_.id(), f.capture_time_ns);
  std::lock_guard lock(mutex_);
  rate_.tick(steadyNs());
}

void CameraNode::fillStatus(msg::NodeStatus& status) {
  std::lock_guard lock(mutex_);
  const double hz = rate_.rate(steadyNs());
  status.set_camera_id(camera_.id());
  addTopicCounters(status, bus::Topic::Frames, frames_pub_.published(), hz);
  auto& m = *status.mutable_metrics();
  m["fps"] = hz;
  m["nominal_fps"] = nominal_fps_;
  m["frames"] = static_cast<double>(seq_);
  m["encode_errors"] = static_cast<double>(encode_errors_);
  m["reconnects"] = static_cast<double>(reconnects_);  // re-opens of a stream after the first
  m["gaps"] = static_cast<double>(gaps_);              // outages after which frames came again
  m["last_gap_s"] = last_gap_s_;                       // the latest one, last frame to next frame, seconds
  switch (state_) {
    case sources::SourceState::kOk:
      status.set_state(msg::RUNNING);
      status.set_detail(describe_);
      break;
    case sources::SourceState::kFrozen:  // frames go on, but they show nothing new
      status.set_state(msg::DEGRADED);
      status.set_detail(std::string(sources::toString(state_)) + ": " + message_);
      break;
    case sources::SourceState::kOffline:
    case sources::SourceState::kEnded:
    case sources::SourceState::kError:
      status.set_state(msg::OFFLINE);
      status.set_detail(std::string(sources::toString(state_)) + ": " + message_);
      break;
  }
}

}  // namespace panoptes::camera_node
