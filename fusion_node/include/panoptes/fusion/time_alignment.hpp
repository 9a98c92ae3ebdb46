#pragma once
// Time alignment (docs/architecture.md, Time): each camera's frames of 2-D tracks are
// buffered by capture time; a fusion step at time T takes, per camera, the
// frame nearest to T within the sync window and moves its tracks to T with
// their image velocity.

#include <deque>
#include <optional>
#include <string>

#include "panoptes/fusion/types.hpp"

namespace panoptes::fusion {

class CameraBuffer {
 public:
  explicit CameraBuffer(std::string camera_id) : camera_id_(std::move(camera_id)) {}

  const std::string& cameraId() const { return camera_id_; }
  // Inserts in capture-time order (frames may arrive out of order); a frame
  // with the capture time of one already held replaces it.
  void add(CameraTracks frame);
  // The frame nearest to `step_ns` with |capture - step| <= window_ns, or
  // nullptr (a dropped frame, a slow camera, a silent one). Fills `timing`.
  const CameraTracks* nearest(Nanos step_ns, Nanos window_ns, CameraTiming* timing) const;
  // No frame captured after step_ns - timeout_ns (or none at all).
  bool silent(Nanos step_ns, Nanos timeout_ns) const;
  // Drops frames older than `oldest_ns`, always keeping the newest one.
  void dropOlderThan(Nanos oldest_ns);
  std::optional<Nanos> newestCapture() const;
  std::size_t size() const { return frames_.size(); }

 private:
  std::string camera_id_;
  std::deque<CameraTracks> frames_;  // ascending capture time
};

// The track moved by dt_s seconds with its image velocity (box and foot).
Track2D predictTrack(const Track2D& track, double dt_s);

}  // namespace panoptes::fusion
