#pragma once
// tracker_node --record: the camera's recording (common/include/panoptes/
// common/recording.hpp), written beside the tracker and off its path. Each
// frame goes, after its tracks are published, into a bounded queue with
// those tracks; the recorder's own thread keeps a JPEG frame's bytes as they
// are, encodes a raw one once, and appends the record. When the queue is
// full the oldest waiting frame is dropped and counted; a failed write (a
// full disk) is counted and logged once per kind, and recording goes on.
// Annotated videos are drawn from the file afterwards (panoptes_report
// annotate), so drawing and video encoding are not paid per frame live.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "panoptes/common/recording.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes::tracker_node {

class FrameRecorder {
 public:
  struct Options {
    std::filesystem::path path;
    std::string camera_id;
    int jpeg_quality = 85;    // for raw frames (a JPEG frame is kept as it came)
    std::size_t queue = 30;   // frames waiting for the recorder's thread (2 s at 15 fps)
    // Called from the recorder's thread with the time a frame took (encode
    // and write); empty: not told.
    std::function<void(Nanos)> on_recorded;
  };
  struct Stats {
    std::uint64_t recorded = 0;
    std::uint64_t dropped = 0;  // pushed out of a full queue
    std::uint64_t errors = 0;   // could not be encoded or written
    std::uint64_t bytes = 0;    // the file's size
    std::int64_t cpu_ns = 0;    // CPU time of the recorder's thread so far
    std::string last_error;
  };

  // nullptr and `error` when the file cannot be created.
  static std::unique_ptr<FrameRecorder> start(Options options, std::string* error);
  // Records what is still queued, then closes the file.
  ~FrameRecorder();
  FrameRecorder(const FrameRecorder&) = delete;
  FrameRecorder& operator=(const FrameRecorder&) = delete;

  // Takes the frame (its bytes are moved, not copied) and a copy of its tracks.
  void push(msg::Frame&& frame, const msg::Tracks2D& tracks, std::int64_t received_ns);
  Stats stats() const;

 private:
  explicit FrameRecorder(Options options, std::unique_ptr<RecordingWriter> writer);
  void run();
  void record(msg::RecordedFrame& item);

  Options options_;
  std::unique_ptr<RecordingWriter> writer_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<msg::RecordedFrame> queue_;
  bool stop_ = false;
  Stats stats_;
  std::thread thread_;
};

}  // namespace panoptes::tracker_node
