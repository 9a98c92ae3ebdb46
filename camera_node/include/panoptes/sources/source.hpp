#pragma once
// Frame sources of camera_node, without any bus: a video file, a folder of
// images, a device or stream URL, and the synthetic world rendered live.
//
// Sources never sleep and never read a clock: the caller passes its time
// in. nextDueNs() says when the next frame is due for real-time pacing
// (nullopt: as soon as the caller likes); pacing itself is the caller's.
// Problems are states with a human message, never exceptions or crashes.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/common/config.hpp"
#include "panoptes/common/redact.hpp"
#include "panoptes/config/camera.pb.h"

namespace cv {
class VideoCapture;
}

namespace panoptes::sim {
class World;
}

namespace panoptes::sources {

enum class SourceState {
  kOk,       // delivering (nullopt from next(): nothing at this moment)
  kEnded,    // no more frames (end of file or folder, scenario end without loop)
  kOffline,  // temporarily without frames (stream dropped, camera outage); retrying
  kError,    // cannot deliver at all (missing file, unreadable video)
  kFrozen,   // delivering, but the same picture for longer than allowed (capture)
};
const char* toString(SourceState s);

struct SourceFrame {
  cv::Mat bgr;                     // CV_8UC3; owned by the frame (the source never writes it again)
  std::int64_t capture_time_ns = 0;  // ns, caller's clock (synthetic: start + index / fps)
  std::uint64_t index = 0;         // index within the source, from 0 (file frame number)
  double nominal_fps = 0;          // frames per second the source promises (0: unknown)
  int scenario_frame = -1;         // synthetic: the World frame rendered; -1 otherwise
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  // The next frame, or nullopt (then see state() and message()).
  virtual std::optional<SourceFrame> next(std::int64_t now_ns) = 0;
  // When the next frame is due or the next reconnect is tried (ns, the
  // caller's clock); nullopt: now.
  virtual std::optional<std::int64_t> nextDueNs() const { return std::nullopt; }
  // When the work for the next frame may begin before it is due (ns, the
  // caller's clock), and that work; nullopt: none to do ahead (the caller
  // then waits for nextDueNs). A synthetic camera renders its next frame
  // then, as a real camera has exposed and read out a frame before it
  // leaves at its capture time; until 2026-12-18 it rendered at the due
  // time, which put the render between capture and the frame's departure
  // and into the moment every tracker of the host starts its frame.
  virtual std::optional<std::int64_t> prepareAtNs() const { return std::nullopt; }
  virtual void prepare() {}
  virtual double nominalFps() const = 0;
  virtual std::string describe() const = 0;  // "video file 'x.avi'"

  SourceState state() const { return state_; }
  const std::string& message() const { return message_; }
  std::uint64_t delivered() const { return delivered_; }
  bool finished() const { return state_ == SourceState::kEnded || state_ == SourceState::kError; }
  // Successful re-opens of a stream after its first (capture sources).
  virtual int reconnects() const { return 0; }

 protected:
  FrameSource() = default;
  void setState(SourceState s, std::string message) {
    state_ = s;
    message_ = std::move(message);
  }
  // Stamps `f`, counts it and sets kOk (with `message`, usually empty).
  std::optional<SourceFrame> deliver(SourceFrame f, std::uint64_t index, std::int64_t capture_time_ns,
                                     double fps, std::string message = {}) {
    f.index = index;
    f.capture_time_ns = capture_time_ns;
    f.nominal_fps = fps;
    ++delivered_;
    setState(SourceState::kOk, std::move(message));
    return f;
  }

 private:
  SourceState state_ = SourceState::kOk;
  std::string message_;
  std::uint64_t delivered_ = 0;
};

// A video file through cv::VideoCapture. Capture time: now_ns. With
// realtime, nextDueNs() paces at the file's frame rate from the first frame.
// A truncated file delivers the frames it has, then kEnded with a message
// naming the frame index it stopped at and the count the container claims.
class VideoFileSource final : public FrameSource {
 public:
  struct Options {
    std::filesystem::path path;
    bool loop = false;
    bool realtime = true;
  };
  explicit VideoFileSource(Options options);
  ~VideoFileSource() override;
  std::optional<SourceFrame> next(std::int64_t now_ns) override;
  std::optional<std::int64_t> nextDueNs() const override;
  double nominalFps() const override { return fps_; }
  std::string describe() const override;
  // Frames the container says it holds (0: unknown).
  std::int64_t claimedFrames() const { return claimed_frames_; }

 private:
  bool open();
  Options options_;
  std::unique_ptr<cv::VideoCapture> capture_;
  double fps_ = 0;
  std::int64_t claimed_frames_ = 0;
  std::uint64_t next_index_ = 0;    // frame index within the file
  std::uint64_t since_start_ = 0;   // frames delivered since pacing started
  std::optional<std::int64_t> pace_start_ns_;
};

// Images in a folder matching a glob pattern, in file name order.
class ImageFolderSource final : public FrameSource {
 public:
  struct Options {
    std::filesystem::path path;
    std::string pattern = "*.png";
    double fps = 15;
    bool loop = false;
    bool realtime = true;
  };
  explicit ImageFolderSource(Options options);
  std::optional<SourceFrame> next(std::int64_t now_ns) override;
  std::optional<std::int64_t> nextDueNs() const override;
  double nominalFps() const override { return options_.fps; }
  std::string describe() const override;
  const std::vector<std::filesystem::path>& files() const { return files_; }

 private:
  Options options_;
  std::vector<std::filesystem::path> files_;
  std::size_t next_ = 0;
  std::uint64_t since_start_ = 0;
  std::optional<std::int64_t> pace_start_ns_;
};

// Every message and description of a capture source shows its url
// through maskCredentials (panoptes/common/redact.hpp).
using panoptes::maskCredentials;

// Compares each frame with the one before on a small grey copy: a camera
// that repeats one picture (a stuck encoder, a frozen stream) is frozen
// once the frames have stayed the same for `after_s`. Time passed in.
class FreezeDetector {
 public:
  FreezeDetector(double after_s, double max_difference) : after_s_(after_s), max_difference_(max_difference) {}
  // Feeds a frame (CV_8UC3) seen at `now_ns`; returns the mean absolute
  // difference to the previous one (grey levels; -1 for the first).
  double update(const cv::Mat& bgr, std::int64_t now_ns);
  void reset();  // a new connection: compare from its first frame
  bool frozen(std::int64_t now_ns) const;
  double sameForS(std::int64_t now_ns) const;  // seconds the picture has stayed the same, 0 if it changed

 private:
  double after_s_, max_difference_;
  cv::Mat last_, grey_, small_;
  std::optional<std::int64_t> same_since_ns_;
};

// A device ("/dev/video0", "0") or URL (rtsp://, http://, a file) through
// cv::VideoCapture (a URL with a scheme through the FFmpeg backend only:
// the other backends ignore the timeouts and print the URL). When it cannot
// be opened or stops, kOffline and a reconnect after a backoff that doubles
// from reconnect_initial_s up to reconnect_max_s (reset by a delivered
// frame). The same picture for frozen_after_s: kFrozen while it lasts.
// Capture time: now_ns.
class CaptureSource final : public FrameSource {
 public:
  struct Options {
    std::string url;
    double reconnect_initial_s = 0.5;
    double reconnect_max_s = 10;
    double read_timeout_s = 5;
    double frozen_after_s = 10;         // 0: never frozen
    double frozen_max_difference = 0.05;
  };
  explicit CaptureSource(Options options);
  ~CaptureSource() override;
  std::optional<SourceFrame> next(std::int64_t now_ns) override;
  std::optional<std::int64_t> nextDueNs() const override;
  double nominalFps() const override { return fps_; }
  std::string describe() const override;
  int reconnects() const override { return reconnects_; }  // successful re-opens after the first
  double backoffS() const { return backoff_s_; }     // the wait that follows the next failure

 private:
  void scheduleRetry(std::int64_t now_ns, const std::string& why);
  Options options_;
  std::unique_ptr<cv::VideoCapture> capture_;
  double fps_ = 0;
  double backoff_s_ = 0;
  std::optional<std::int64_t> retry_at_ns_;  // set while offline
  std::uint64_t next_index_ = 0;
  std::uint64_t frames_this_connection_ = 0;
  bool opened_once_ = false;
  int reconnects_ = 0;
  int failures_ = 0;  // failed attempts since the latest frame
  FreezeDetector freeze_;
};

// A camera of a sim::World rendered live: frame k has capture time
// start + k / fps, where start is Options::start_ns or else the first now_ns
// given. Frames inside the camera's scenario outage are skipped (kOffline
// meanwhile). At the scenario's end: loop, or kEnded.
class SyntheticSource final : public FrameSource {
 public:
  struct Options {
    std::size_t camera = 0;      // index into world->cameras()
    double fps = 0;              // 0: the scenario's
    bool loop = true;
    bool realtime = true;
    std::optional<std::int64_t> start_ns;
  };
  SyntheticSource(std::shared_ptr<const sim::World> world, Options options);
  std::optional<SourceFrame> next(std::int64_t now_ns) override;
  std::optional<std::int64_t> nextDueNs() const override;
  // Half a frame period before the next frame is due (realtime only).
  std::optional<std::int64_t> prepareAtNs() const override;
  void prepare() override;  // renders the next frame ahead
  double nominalFps() const override { return fps_; }
  std::string describe() const override;
  const sim::World& world() const { return *world_; }

 private:
  static constexpr std::uint64_t kNone = ~std::uint64_t{0};
  std::int64_t timeOf(std::uint64_t k) const;
  // The world frame source frame k shows (modulo the scenario when it
  // loops); nullopt past the end of a scenario that does not loop.
  std::optional<int> worldFrameOf(std::uint64_t k) const;
  std::shared_ptr<const sim::World> world_;
  Options options_;
  double fps_ = 0;
  std::uint64_t next_k_ = 0;
  std::optional<std::int64_t> start_ns_;
  cv::Mat buffer_;
  cv::Mat prepared_;                 // rendered ahead: source frame prepared_k_
  std::uint64_t prepared_k_ = kNone;
};

struct MadeSource {
  std::unique_ptr<FrameSource> source;  // null on error
  std::string error;                    // names the camera and the path or field
  bool ok() const { return source != nullptr; }
};

// The source a Camera config describes; relative paths are resolved
// against the site file's folder.
MadeSource makeSource(const config::Camera& camera, const config::LoadedSite& site);

}  // namespace panoptes::sources
