#pragma once
// The camera grid's pictures (docs/console.md): the latest frame of each
// camera with its latest tracks drawn, as JPEG, encoded once per frame and
// size however many viewers ask, and a pace per viewer and camera. No DDS,
// no clock. Thread-safe (the HTTP handlers call it from their threads, the
// bus callbacks put frames in).

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes::console {

struct Picture {
  std::shared_ptr<const std::string> jpeg;
  std::uint64_t seq = 0;          // Frame.seq
  Nanos capture_ns = 0;
  Nanos received_ns = 0;          // when the frame reached the console
  std::uint32_t tracks = 0;       // tracks drawn
};

class FrameStore {
 public:
  explicit FrameStore(int jpeg_quality) : quality_(jpeg_quality) {}
  void put(std::shared_ptr<const msg::Frame> frame, Nanos received_ns);
  void putTracks(const msg::Tracks2D& tracks);
  // The latest frame of `camera` with its tracks, at most `max_width`
  // pixels wide (0: as it came), or nullopt when none came or it cannot be
  // decoded (`error` says why).
  std::optional<Picture> picture(const std::string& camera, int max_width, std::string* error = nullptr);
  // Seq of the latest frame of `camera` (0: none).
  std::uint64_t latestSeq(const std::string& camera) const;
  // Drops what is kept of `camera` (nobody watches it any more).
  void forget(const std::string& camera);
  std::uint64_t encoded() const;  // JPEGs made so far

 private:
  struct Entry {
    std::shared_ptr<const msg::Frame> frame;
    Nanos received_ns = 0;
    msg::Tracks2D tracks;          // the latest of this camera
    std::map<int, Picture> cache;  // by width, for the frame above
  };
  int quality_;
  mutable std::mutex mutex_;
  std::map<std::string, Entry> cameras_;
  std::uint64_t encoded_ = 0;
};

// Each viewer gets at most `max_fps` pictures a second of each camera.
class Pacer {
 public:
  explicit Pacer(double max_fps) : interval_(fromSeconds(1.0 / max_fps)) {}
  // How long the viewer must wait before its next picture of `camera`
  // (0: now); the picture is then booked for now + that wait. nullopt when
  // the viewer already holds a booking for later than one interval from now
  // (it asks faster than it may, in parallel): refused, nothing booked.
  std::optional<Nanos> book(const std::string& viewer, const std::string& camera, Nanos now);
  // Forgets viewers idle for more than `idle`.
  void prune(Nanos now, Nanos idle);
  Nanos interval() const { return interval_; }

 private:
  Nanos interval_;
  std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, Nanos> next_;
};

}  // namespace panoptes::console
