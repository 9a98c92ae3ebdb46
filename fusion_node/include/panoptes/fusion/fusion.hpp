#pragma once
// The fusion core: 2-D tracks of N calibrated cameras in, 3-D targets with
// global identities out. No DDS, no logging, no clock: the caller passes the
// step time (capture-time clock).
//
// One step function:
//
//   Targets fuse(const Observations& arrived, Nanos step_time_ns);
//
// `arrived` holds the CameraTracks received since the previous call (any
// cameras, any order, possibly none); they are buffered per camera by
// capture time, so the node adapter only collects messages between steps
// and calls fuse() at the fusion rate with step_time_ns a little behind the
// newest capture time (latency_budget_s) so late cameras still make it.
// Each step then:
//   1. time alignment: per camera the frame nearest to the step time within
//      sync_window_s, its tracks moved to the step time with their image
//      velocity; a camera silent for camera_timeout_s is left out and its
//      track memory forgotten;
//   2. prediction of every 3-D target to the step time (Kalman, constant
//      velocity);
//   3. association: a 2-D track already known to belong to a target keeps
//      it while it stays within the gates (widened: its tracker's identity
//      is evidence of its own); the others are assigned per camera by the
//      Hungarian method against the predicted targets (cost: ground-plane
//      distance of the foot point over gate_ground_m plus foot reprojection
//      error over the pixel gate, both gated; the foot compared is the box
//      bottom the target's body would make there, see 4); what is left is
//      clustered across cameras (same gates, one track per camera) and each
//      cluster starts a tentative target. The pixel gate is
//      gate_reprojection_px, or by default a share (gate_reprojection_height)
//      of the image height of a person standing there: a box errs in
//      proportion to the person's size in the image;
//   4. triangulation of each seen target: the foot point on the ground
//      (reprojection error minimised over x, y with z = 0, after removing
//      the offset between a box's bottom centre and the ground point that
//      a vertical body of body_radius_m / foot_radius_m predicts); views
//      beyond the pixel gate are dropped worst first; the head (top
//      centre of the box, N-view DLT + Gauss-Newton) gives the height; one
//      camera: its ground intersection with single_camera_noise_m. The
//      Kalman measurement covariance combines per camera the pixel noise
//      through the ground Jacobian and measurement_noise_m;
//   5. Kalman update; evidence of the cameras: a camera whose image holds
//      the target's whole body, not hidden behind a nearer target, saw it
//      or, when no box of that camera (any track state) covers where the
//      body would be, contradicts it. Lifecycle: tentative -> confirmed
//      after confirm_hits steps seen, once by confirm_min_cameras cameras
//      at once (0: two where two cameras have a clear view, else one) and
//      not weak; weak (contradicted while seen by one camera, or by more
//      cameras than see it) for contradicted_max_s -> deleted; unseen ->
//      coasting -> deleted after max_coast_s, reported once with state
//      kDeleted. Two targets seen by disjoint cameras closer than
//      merge_distance_m are merged into the older one when no camera of
//      theirs would show them apart (their bodies' boxes overlap there):
//      two people standing together stay two.
//
// 2-D tracks: confirmed ones are measurements (tentative ones only with
// use_tentative_tracks), coasting ones are not, nor is a box cut by the
// bottom or a side of the image (its bottom is not the feet); deleted ones
// end their memory entry.

#include <cstdint>
#include <memory>
#include <vector>

#include "panoptes/config/fusion.pb.h"
#include "panoptes/geometry/camera_model.hpp"
#include "panoptes/common/expected.hpp"
#include "panoptes/fusion/types.hpp"

namespace panoptes::fusion {

class Fusion {
 public:
  // Errors: no cameras, duplicate camera ids, bad config values.
  static Expected<Fusion> create(const config::FusionConfig& config, std::vector<geometry::CameraModel> cameras);

  Fusion(Fusion&&) noexcept;
  Fusion& operator=(Fusion&&) noexcept;
  ~Fusion();

  Targets fuse(const Observations& arrived, Nanos step_time_ns);

  // Frames from cameras fusion does not know, and frames that arrived after
  // the steps that could have used them; both are dropped.
  std::uint64_t unknownCameraFrames() const;
  std::uint64_t lateFrames() const;

 private:
  struct State;
  explicit Fusion(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace panoptes::fusion
