#pragma once
// What a node that takes a site's frames (a tracker its camera's, the alarm
// node for snapshots, the console for its camera grid) refuses before a
// frame takes room in its queue, each refusal counted by its reason
// (docs/security.md, "Bounded, validated ingestion"):
//   frames_camera  a key that is not one of the gate's cameras, or a
//                  payload naming another camera than its key;
//   frames_shape   another encoding or size than the camera's
//                  (frameShapeOf: a rogue's 8K frames would hold 100 MB
//                  each in a queue);
//   frames_ahead   a capture time ahead of this host's clock by more than
//                  the site's max_clock_ahead_s;
//   frames_writer  another writer than the one that holds the camera's
//                  channel (WriterHold: while the camera node's writer is
//                  alive; a restarted camera is taken once the old writer
//                  has been silent for the hold).
// Thread-safe: the middleware calls it from its receive threads.
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "panoptes/common/config.hpp"
#include "panoptes/common/frame_codec.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/common/writer_hold.hpp"
#include "panoptes/frame.pb.h"

namespace panoptes {

// The size a camera's frames have on the bus: its resize, else its
// calibration's image size (intrinsics, or the model's), else any size.
FrameShape siteFrameShape(const config::Camera& camera, const std::filesystem::path& site_dir);

class FrameGate {
 public:
  // How long a camera's frames writer must be silent before another writer
  // on its channel is taken (a restarted camera node): 30 frames at 15 fps.
  static constexpr double kWriterHoldS = 2.0;

  FrameGate(std::map<std::string, FrameShape> cameras, double max_clock_ahead_s,
            Nanos writer_hold_ns = fromSeconds(kWriterHoldS));
  // The gate of `camera_ids` of a site (std::invalid_argument for one that
  // is not a camera of the site), with the site's max_clock_ahead_s.
  FrameGate(const config::LoadedSite& site, const std::vector<std::string>& camera_ids);

  // "" when the frame, received under `key` from `writer` at these clocks,
  // is taken; else why not (counted under its reason).
  std::string admit(const msg::Frame& frame, std::string_view key, std::uint64_t writer, Nanos wall_now_ns,
                    Nanos steady_now_ns);

  // Refusals so far by reason (frames_camera, frames_shape, frames_ahead,
  // frames_writer; those that happened), and their total.
  std::map<std::string, std::uint64_t> refusals() const;
  std::uint64_t refused() const;
  // Adds each reason's count to `metrics` as refused.<reason>.
  template <class Metrics>
  void addMetrics(Metrics& metrics) const {
    for (const auto& [reason, n] : refusals()) metrics["refused." + reason] += static_cast<double>(n);
  }

 private:
  std::string refuse(const char* reason, std::string why);

  const std::map<std::string, FrameShape> cameras_;
  const double max_ahead_s_;
  mutable std::mutex mutex_;
  WriterHold hold_;
  std::map<std::string, std::uint64_t> refusals_;
};

}  // namespace panoptes
