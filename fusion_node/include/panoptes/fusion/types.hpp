#pragma once
// What goes into and comes out of the fusion core. They mirror the bus
// payloads field by field (panoptes.msg.Tracks2D / Track2D in tracks2d.proto
// and Targets3D / Target3D / CameraTiming in targets3d.proto), enum values
// included, so the node adapter converts with plain assignments.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>

#include "panoptes/appearance/appearance.hpp"

namespace panoptes::fusion {

using Nanos = std::int64_t;  // ns since the epoch on the capture-time clock

// panoptes.msg.TrackState (same numbers).
enum class TrackState : int { kUnspecified = 0, kTentative = 1, kConfirmed = 2, kCoasting = 3, kDeleted = 4 };

// panoptes.msg.Appearance: a person's look as the tracker measured it.
using Appearance = appearance::Appearance;

// panoptes.msg.Track2D.
struct Track2D {
  std::uint64_t id = 0;        // unique per camera for the tracker's lifetime
  cv::Rect2d box;              // pixels (distorted image)
  cv::Point2d foot;            // bottom centre of the box, pixels
  cv::Point2d velocity;        // pixels per second
  TrackState state = TrackState::kConfirmed;
  double score = 1;
  Appearance appearance;
};

// panoptes.msg.Tracks2D: one camera's tracks in one processed frame (empty
// tracks: the camera looked and saw nothing).
struct CameraTracks {
  std::string camera_id;
  std::uint64_t frame_seq = 0;
  Nanos capture_time_ns = 0;
  std::vector<Track2D> tracks;
};

using Observations = std::vector<CameraTracks>;

// panoptes.msg.TargetState (same numbers).
enum class TargetState : int { kTentative = 1, kConfirmed = 2, kCoasting = 3, kDeleted = 4 };

// panoptes.msg.TrackRef.
struct TrackRef {
  std::string camera_id;
  std::uint64_t track_id = 0;
  double reprojection_error_px = 0;  // foot point reprojected vs observed
};

// panoptes.msg.Target3D.
struct Target {
  std::uint64_t global_id = 0;  // from 1, stable across cameras and time
  cv::Point3d position;         // metres, foot point on the ground (z = 0)
  cv::Point3d velocity;         // metres per second (z = 0)
  // Position covariance, 3x3 row-major, m^2 (Kalman posterior; the z row
  // and column are 0 because the foot point is constrained to the ground).
  std::array<double, 9> covariance{};
  std::vector<std::string> cameras;  // cameras that saw the target in this step
  double residual_px = 0;            // RMS foot reprojection error over those cameras
  TargetState state = TargetState::kTentative;
  std::vector<TrackRef> tracks;
  double height_m = 0;  // 0: unknown
  Nanos first_seen_ns = 0;
};

// panoptes.msg.CameraTiming.
struct CameraTiming {
  std::string camera_id;
  double lag_ms = 0;   // step time minus capture time of the newest observation
  double skew_ms = 0;  // capture time of the used observation minus step time
  bool used = false;   // an observation of this camera fell in the sync window
};

// panoptes.msg.Targets3D.
struct Targets {
  Nanos time_ns = 0;
  std::uint64_t step = 0;  // from 1
  std::vector<Target> targets;
  std::vector<CameraTiming> cameras;
  Nanos oldest_capture_ns = 0;  // oldest capture time used in this step (0: none)
};

}  // namespace panoptes::fusion
