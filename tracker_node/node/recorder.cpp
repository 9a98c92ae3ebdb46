#include "recorder.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

#include <spdlog/spdlog.h>

#include "panoptes/common/frame_codec.hpp"

namespace panoptes::tracker_node {

std::unique_ptr<FrameRecorder> FrameRecorder::start(Options options, std::string* error) {
  auto writer = RecordingWriter::create(options.path, options.camera_id, error);
  if (!writer) return nullptr;
  return std::unique_ptr<FrameRecorder>(new FrameRecorder(std::move(options), std::move(writer)));
}

FrameRecorder::FrameRecorder(Options options, std::unique_ptr<RecordingWriter> writer)
    : options_(std::move(options)), writer_(std::move(writer)) {
  thread_ = std::thread([this] { run(); });
}

FrameRecorder::~FrameRecorder() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

void FrameRecorder::push(msg::Frame&& frame, const msg::Tracks2D& tracks, std::int64_t received_ns) {
  msg::RecordedFrame item;
  *item.mutable_frame() = std::move(frame);
  *item.mutable_tracks() = tracks;
  item.set_received_ns(received_ns);
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= options_.queue) {
      queue_.pop_front();
      ++stats_.dropped;
    }
    queue_.push_back(std::move(item));
  }
  wake_.notify_one();
}

FrameRecorder::Stats FrameRecorder::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

void FrameRecorder::run() {
  // Behind tracking: a recording may wait (its queue holds options_.queue
  // frames, drops counted), the tracks and the alarms they lead to may
  // not. On a loaded host the recorder writes in the time the frames leave
  // free, not in the moment every tracker starts its frame. (Linux: a
  // thread's own nice value.)
  constexpr int kNicer = 10;
  const auto tid = static_cast<id_t>(::gettid());
  errno = 0;
  const int nice_now = ::getpriority(PRIO_PROCESS, tid);
  if (errno == 0 && ::setpriority(PRIO_PROCESS, tid, std::min(19, nice_now + kNicer)) != 0)
    spdlog::debug("recorder: could not lower its priority: {}", std::strerror(errno));
  for (;;) {
    msg::RecordedFrame item;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopped, and everything queued is written
      item = std::move(queue_.front());
      queue_.pop_front();
    }
    record(item);
  }
}

void FrameRecorder::record(msg::RecordedFrame& item) {
  const Nanos t0 = steadyNs();
  std::string error;
  msg::Frame& frame = *item.mutable_frame();
  bool ok = true;
  if (frame.encoding() != msg::JPEG) {
    // The raw bytes wrapped (no copy), encoded once; the JPEG replaces them.
    const cv::Mat image = decodeFrame(frame, &error);
    msg::Frame jpeg;
    ok = !image.empty() && encodeFrame(image, msg::JPEG, options_.jpeg_quality, &jpeg, &error);
    if (ok) {
      frame.set_encoding(msg::JPEG);
      frame.set_step(0);
      frame.set_data(std::move(*jpeg.mutable_data()));
    } else {
      error = "frame " + std::to_string(frame.seq()) + " cannot be encoded: " + error;
    }
  }
  if (ok) ok = writer_->append(item, &error);
  const Nanos took = steadyNs() - t0;
  bool tell = false;
  {
    std::lock_guard lock(mutex_);
    if (ok) {
      ++stats_.recorded;
    } else {
      ++stats_.errors;
      tell = stats_.errors == 1 || stats_.errors % 100 == 0;  // a full disk fails every frame
      stats_.last_error = error;
    }
    stats_.bytes = writer_->bytes();
    timespec cpu{};
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu) == 0)
      stats_.cpu_ns = static_cast<std::int64_t>(cpu.tv_sec) * 1'000'000'000 + cpu.tv_nsec;
  }
  if (tell)
    spdlog::error("--record: {} ({} frame(s) not recorded so far, counted as record_errors; recording goes on)", error,
                  stats().errors);
  if (ok && options_.on_recorded) options_.on_recorded(took);
}

}  // namespace panoptes::tracker_node
