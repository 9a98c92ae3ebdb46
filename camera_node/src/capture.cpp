// CaptureSource: a device or URL with reconnects and exponential backoff.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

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

}  // namespace

CaptureSource::CaptureSource(Options options) : options_(std::move(options)) {
  backoff_s_ = std::max(0.001, options_.reconnect_initial_s);
  if (options_.url.empty()) setState(SourceState::kError, "capture source has no url");
  if (options_.reconnect_max_s < options_.reconnect_initial_s) options_.reconnect_max_s = options_.reconnect_initial_s;
}

CaptureSource::~CaptureSource() = default;

std::string CaptureSource::describe() const { return "capture '" + options_.url + "'"; }

std::optional<std::int64_t> CaptureSource::nextDueNs() const { return retry_at_ns_; }

void CaptureSource::scheduleRetry(std::int64_t now_ns, const std::string& why) {
  capture_.reset();
  retry_at_ns_ = now_ns + fromSeconds(backoff_s_);
  setState(SourceState::kOffline, describe() + ": " + why + "; reconnecting in " + seconds(backoff_s_));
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
      else
        ok = cap->open(options_.url, cv::CAP_ANY,
                       {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv::CAP_PROP_READ_TIMEOUT_MSEC, ms});
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok || !cap->isOpened()) {
      scheduleRetry(now_ns, "cannot open");
      return std::nullopt;
    }
    capture_ = std::move(cap);
    fps_ = capture_->get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0) || !std::isfinite(fps_)) fps_ = 0;
    if (opened_once_) ++reconnects_;
    opened_once_ = true;
    frames_this_connection_ = 0;
    retry_at_ns_.reset();
  }
  SourceFrame f;
  bool ok = false;
  try {
    ok = capture_->read(f.bgr) && !f.bgr.empty();
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    scheduleRetry(now_ns, "stream stopped after " + std::to_string(frames_this_connection_) + " frames");
    return std::nullopt;
  }
  if (f.bgr.type() != CV_8UC3) {
    scheduleRetry(now_ns, "frames are not 8-bit BGR");
    return std::nullopt;
  }
  backoff_s_ = std::max(0.001, options_.reconnect_initial_s);
  ++frames_this_connection_;
  return deliver(std::move(f), next_index_++, now_ns, fps_);
}

}  // namespace panoptes::sources
