// VideoFileSource and ImageFolderSource.
#include <fnmatch.h>

#include <algorithm>
#include <cmath>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/sources/source.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::sources {

namespace fs = std::filesystem;

const char* toString(SourceState s) {
  switch (s) {
    case SourceState::kOk: return "ok";
    case SourceState::kEnded: return "ended";
    case SourceState::kOffline: return "offline";
    case SourceState::kError: return "error";
    case SourceState::kFrozen: return "frozen";
  }
  return "?";
}

namespace {

// Due time of the k-th frame since `start` at `fps`.
std::optional<std::int64_t> paced(const std::optional<std::int64_t>& start, std::uint64_t k, double fps,
                                  bool realtime) {
  if (!realtime || !start || !(fps > 0)) return std::nullopt;
  return frameTimeNs(*start, static_cast<std::int64_t>(k), fps);
}

}  // namespace

// --- VideoFileSource -------------------------------------------------------

VideoFileSource::VideoFileSource(Options options) : options_(std::move(options)) {
  std::error_code ec;
  if (!fs::exists(options_.path, ec)) {
    setState(SourceState::kError, "video file '" + options_.path.string() + "' does not exist");
    return;
  }
  if (!fs::is_regular_file(options_.path, ec)) {
    setState(SourceState::kError, "video file '" + options_.path.string() + "' is not a regular file");
    return;
  }
  if (!open())
    setState(SourceState::kError,
             "video file '" + options_.path.string() + "' cannot be opened as a video (unreadable or not a video)");
}

VideoFileSource::~VideoFileSource() = default;

bool VideoFileSource::open() {
  capture_ = std::make_unique<cv::VideoCapture>();
  if (!capture_->open(options_.path.string(), cv::CAP_ANY) || !capture_->isOpened()) {
    capture_.reset();
    return false;
  }
  fps_ = capture_->get(cv::CAP_PROP_FPS);
  if (!(fps_ > 0) || !std::isfinite(fps_)) fps_ = 0;
  const double n = capture_->get(cv::CAP_PROP_FRAME_COUNT);
  claimed_frames_ = n > 0 && std::isfinite(n) ? static_cast<std::int64_t>(std::llround(n)) : 0;
  next_index_ = 0;
  return true;
}

std::string VideoFileSource::describe() const { return "video file '" + options_.path.string() + "'"; }

std::optional<std::int64_t> VideoFileSource::nextDueNs() const {
  return paced(pace_start_ns_, since_start_, fps_, options_.realtime);
}

std::optional<SourceFrame> VideoFileSource::next(std::int64_t now_ns) {
  if (finished() || !capture_) return std::nullopt;
  SourceFrame f;
  for (int attempt = 0; attempt < 2; ++attempt) {
    bool ok = false;
    try {
      ok = capture_->read(f.bgr) && !f.bgr.empty();
    } catch (const cv::Exception& e) {
      // A damaged container can make a backend throw; treat it as the end.
      setState(SourceState::kOk, std::string("decoder error: ") + e.what());
      ok = false;
    }
    if (ok) break;
    const std::uint64_t stopped = next_index_;
    const bool truncated = claimed_frames_ > 0 && static_cast<std::int64_t>(stopped) < claimed_frames_;
    if (stopped == 0 && delivered() == 0) {
      setState(SourceState::kError, describe() + ": no frame could be decoded");
      return std::nullopt;
    }
    if (truncated) {
      setState(SourceState::kEnded, describe() + " is truncated: stopped at frame index " + std::to_string(stopped) +
                                        " (frames 0.." + std::to_string(stopped - 1) +
                                        " delivered), the container claims " + std::to_string(claimed_frames_) +
                                        " frames");
      return std::nullopt;
    }
    if (!options_.loop || attempt > 0 || !open()) {
      setState(SourceState::kEnded,
               describe() + ": end of file after " + std::to_string(stopped) + " frames (stopped at frame index " +
                   std::to_string(stopped) + ")");
      return std::nullopt;
    }
  }
  if (f.bgr.type() != CV_8UC3) {
    setState(SourceState::kError, describe() + ": frames are not 8-bit BGR");
    return std::nullopt;
  }
  if (!pace_start_ns_) pace_start_ns_ = now_ns;
  ++since_start_;
  return deliver(std::move(f), next_index_++, now_ns, fps_);
}

// --- ImageFolderSource -----------------------------------------------------

ImageFolderSource::ImageFolderSource(Options options) : options_(std::move(options)) {
  std::error_code ec;
  if (!fs::is_directory(options_.path, ec)) {
    setState(SourceState::kError, "image folder '" + options_.path.string() + "' does not exist or is not a folder");
    return;
  }
  for (fs::directory_iterator it(options_.path, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    const std::string name = it->path().filename().string();
    if (fnmatch(options_.pattern.c_str(), name.c_str(), 0) == 0) files_.push_back(it->path());
  }
  if (ec) {
    setState(SourceState::kError, "image folder '" + options_.path.string() + "' cannot be read: " + ec.message());
    return;
  }
  std::sort(files_.begin(), files_.end());
  if (files_.empty())
    setState(SourceState::kError,
             "image folder '" + options_.path.string() + "' has no file matching '" + options_.pattern + "'");
  if (!(options_.fps > 0)) setState(SourceState::kError, describe() + ": fps must be > 0");
}

std::string ImageFolderSource::describe() const {
  return "image folder '" + options_.path.string() + "' (" + options_.pattern + ")";
}

std::optional<std::int64_t> ImageFolderSource::nextDueNs() const {
  return paced(pace_start_ns_, since_start_, options_.fps, options_.realtime);
}

std::optional<SourceFrame> ImageFolderSource::next(std::int64_t now_ns) {
  if (finished()) return std::nullopt;
  std::string skipped;
  // At most one pass over the folder per call (all unreadable: an error).
  for (std::size_t tries = 0; tries < files_.size(); ++tries) {
    if (next_ >= files_.size()) {
      if (!options_.loop) {
        setState(SourceState::kEnded, describe() + ": end of folder after " + std::to_string(files_.size()) +
                                          " images" + skipped);
        return std::nullopt;
      }
      next_ = 0;
    }
    const std::size_t i = next_++;
    SourceFrame f;
    f.bgr = cv::imread(files_[i].string(), cv::IMREAD_COLOR);
    if (f.bgr.empty()) {
      skipped = "; skipped unreadable image '" + files_[i].string() + "'";
      continue;
    }
    if (!pace_start_ns_) pace_start_ns_ = now_ns;
    ++since_start_;
    return deliver(std::move(f), i, now_ns, options_.fps, skipped.empty() ? "" : skipped.substr(2));
  }
  setState(SourceState::kError, describe() + ": no image could be read" + skipped);
  return std::nullopt;
}

}  // namespace panoptes::sources
