#pragma once
// The tracker core's value types: a 2-D track as the core reports it, and
// the small error value its factory returns. Enum numbers equal those of
// panoptes.msg.TrackState / panoptes.msg.MatchMethod (tracks2d.proto), so the
// node adapter converts with a static_cast.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/types.hpp>

#include "panoptes/appearance/appearance.hpp"
#include "panoptes/common/expected.hpp"

namespace panoptes::tracker {

enum class TrackState : std::uint8_t {
  kTentative = 1,  // seen, fewer detection hits than confirm_hits
  kConfirmed = 2,  // measured in this frame
  kCoasting = 3,   // not measured in this frame; the box is the prediction
  kDeleted = 4,    // reported once, in the frame the track ends
};

// How a track's position was found in this frame.
enum class MatchMethod : std::uint8_t {
  kSqdiff = 1,        // cv::TM_SQDIFF
  kSqdiffNormed = 2,  // cv::TM_SQDIFF_NORMED
  kCcorr = 3,         // cv::TM_CCORR
  kCcorrNormed = 4,   // cv::TM_CCORR_NORMED
  kCcoeff = 5,        // cv::TM_CCOEFF
  kCcoeffNormed = 6,  // cv::TM_CCOEFF_NORMED
  kColor = 7,         // hue back-projection + CamShift
  kDetection = 8,     // associated foreground detection only
  kPrediction = 9,    // no measurement: Kalman prediction
};

const char* name(MatchMethod method);
const char* name(TrackState state);

struct Track {
  std::uint64_t id = 0;             // unique for the tracker's lifetime, from 1
  cv::Rect2d box;                   // pixels
  cv::Point2d foot;                 // bottom centre of the box, pixels
  double score = 0;                 // match score mapped to [0, 1], 1 = perfect
  cv::Point2d velocity;             // pixels per second (Kalman filter)
  TrackState state = TrackState::kTentative;
  MatchMethod method = MatchMethod::kDetection;
  std::uint32_t hits = 0;           // frames in which the track was measured
  std::uint32_t age = 0;            // frames since the track was created
  double coast_s = 0;               // seconds since the last measurement
  std::vector<cv::Point2d> path;    // foot points, oldest first, at most max_path
  // Its look (upper and lower body colours), blended from the frames in
  // which its detection was its alone; not usable until it was measured.
  appearance::Appearance look;
};
using Tracks = std::vector<Track>;

// What a MOTChallenge result file of this tracker holds: the tracks measured
// in this frame and, only when asked (max_coast_s > 0), coasting ones for up
// to max_coast_s (a target hidden for a moment, reported where it is
// predicted). A coasting box is a prediction, not a result: an outside
// evaluator counts the ones that missed as false positives.
inline bool inResults(const Track& t, double max_coast_s = 0) {
  if (t.state == TrackState::kConfirmed) return true;
  return max_coast_s > 0 && t.state == TrackState::kCoasting && t.coast_s <= max_coast_s;
}

}  // namespace panoptes::tracker
