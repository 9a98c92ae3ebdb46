// CaptureSource: a device or URL with reconnects and exponential backoff.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/sources/source.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::sources {

namespace {

bool allDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}


std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

// A URL with a scheme ("rtsp://", "http://"): a network stream.
bool isStreamUrl(const std::string& s) { return s.find("://") != std::string::npos; }

}  // namespace

double FreezeDetector::update(const cv::Mat& bgr, std::int64_t now_ns) {
  cv::cvtColor(bgr, grey_, cv::COLOR_BGR2GRAY);
  // Nearest, not area: averaging would hide a live scene's small changes.
  cv::resize(grey_, small_, cv::Size(160, 120), 0, 0, cv::INTER_NEAREST);
  double difference = -1;
  if (!last_.empty()) {
    cv::absdiff(small_, last_, grey_);
    difference = cv::mean(grey_)[0];
  }
  if (difference >= 0 && difference <= max_difference_) {
    if (!same_since_ns_) same_since_ns_ = now_ns;
  } else {
    same_since_ns_.reset();
  }
  std::swap(last_, small_);
  return difference;
}

void FreezeDetector::reset() {
  last_.release();
  same_since_ns_.reset();
}

double FreezeDetector::sameForS(std::int64_t now_ns) const {
  return same_since_ns_ ? toSeconds(now_ns - *same_since_ns_) : 0.0;
}

bool FreezeDetector::frozen(std::int64_t now_ns) const {
  return after_s_ > 0 && same_since_ns_ && sameForS(now_ns) >= after_s_;
}

CaptureSource::CaptureSource(Options options)
    : options_(std::move(options)), freeze_(options_.frozen_after_s, options_.frozen_max_difference) {
  backoff_s_ = std::max(0.001, options_.reconnect_initial_s);
  // FFmpeg probes a live stream for up to 5 s by default (measured 1.9 s
  // of an H.264 RTSP stream at 15 fps): the open timeout cuts that short
  // and leaves a capture that reads nothing, and what was probed comes out
  // as a burst of stale frames. Half a second finds the stream's parameters
  // (0.76 s to the first frame); OPENCV_FFMPEG_CAPTURE_OPTIONS set by the
  // user wins. Set once, here, not at every open.
  if (isStreamUrl(options_.url)) setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "analyzeduration;500000", 0);
  if (options_.url.empty()) setState(SourceState::kError, "capture source has no url");
  if (options_.reconnect_max_s < options_.reconnect_initial_s) options_.reconnect_max_s = options_.reconnect_initial_s;
}

CaptureSource::~CaptureSource() = default;

std::string CaptureSource::describe() const { return "capture '" + maskCredentials(options_.url) + "'"; }

std::optional<std::int64_t> CaptureSource::nextDueNs() const { return retry_at_ns_; }

void CaptureSource::scheduleRetry(std::int64_t now_ns, const std::string& why) {
  capture_.reset();
  retry_at_ns_ = now_ns + fromSeconds(backoff_s_);
  ++failures_;  // the attempt number makes each retry's message (and log line) its own
  setState(SourceState::kOffline, describe() + ": " + why + "; reconnecting in " + seconds(backoff_s_) + " (attempt " +
                                      std::to_string(failures_) + ")");
  backoff_s_ = std::min(options_.reconnect_max_s, backoff_s_ * 2);
}

std::optional<SourceFrame> CaptureSource::next(std::int64_t now_ns) {
  if (finished()) return std::nullopt;
  if (!capture_) {
    if (retry_at_ns_ && now_ns < *retry_at_ns_) return std::nullopt;
    auto cap = std::make_unique<cv::VideoCapture>();
    const int ms = static_cast<int>(std::lround(std::max(0.1, options_.read_timeout_s) * 1000));
    bool ok = false;
    try {
      if (allDigits(options_.url))
        ok = cap->open(std::stoi(options_.url), cv::CAP_ANY,
                       {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv::CAP_PROP_READ_TIMEOUT_MSEC, ms});
      else  // A stream through FFmpeg alone: with CAP_ANY a failed open went on to GStreamer (no
            // timeout: 20 s on a silent server) and CAP_IMAGES (which logs the URL, password and all).
        ok = cap->open(options_.url, isStreamUrl(options_.url) ? cv::CAP_FFMPEG : cv::CAP_ANY,
                       {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv::CAP_PROP_READ_TIMEOUT_MSEC, ms});
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok || !cap->isOpened()) {
      scheduleRetry(now_ns, isStreamUrl(options_.url)
                                ? "cannot open (no server, wrong path or credentials, or no answer within " +
                                      seconds(options_.read_timeout_s) + ")"
                                : "cannot open");
      return std::nullopt;
    }
    capture_ = std::move(cap);
    fps_ = capture_->get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0) || !std::isfinite(fps_)) fps_ = 0;
    if (opened_once_) ++reconnects_;
    opened_once_ = true;
    frames_this_connection_ = 0;
    retry_at_ns_.reset();
    freeze_.reset();
  }
  SourceFrame f;
  bool ok = false;
  const std::int64_t read_start = steadyNs();
  try {
    ok = capture_->read(f.bgr) && !f.bgr.empty();
  } catch (const cv::Exception&) {
    ok = false;
  }
  // read() blocks until the stream's next frame (up to a frame period): a
  // frame is stamped when it came, not when the node began to wait for it.
  // (A failed read keeps `now_ns`: the retry is scheduled from the caller's
  // clock, as before.)
  const std::int64_t arrived_ns = now_ns + (steadyNs() - read_start);
  if (!ok) {
    scheduleRetry(now_ns, "stream stopped after " + std::to_string(frames_this_connection_) + " frames" +
                              (isStreamUrl(options_.url)
                                   ? " (ended, or no frame within " + seconds(options_.read_timeout_s) + ")"
                                   : std::string()));
    return std::nullopt;
  }
  if (f.bgr.type() != CV_8UC3) {
    scheduleRetry(now_ns, "frames are not 8-bit BGR");
    return std::nullopt;
  }
  backoff_s_ = std::max(0.001, options_.reconnect_initial_s);
  failures_ = 0;
  ++frames_this_connection_;
  freeze_.update(f.bgr, arrived_ns);
  auto out = deliver(std::move(f), next_index_++, arrived_ns, fps_);
  if (freeze_.frozen(arrived_ns))
    setState(SourceState::kFrozen, describe() + ": the same picture for " + seconds(freeze_.sameForS(arrived_ns)) +
                                       " (frozen_after_s " + seconds(options_.frozen_after_s) + ")");
  return out;
}

}  // namespace panoptes::sources
