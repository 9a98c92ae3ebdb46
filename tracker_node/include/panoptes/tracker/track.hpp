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
};
using Tracks = std::vector<Track>;

// A setting the caller must fix: the field named as in tracker.proto.
struct Error {
  std::string field;
  std::string message;
  std::string str() const { return field.empty() ? message : field + ": " + message; }
};

// A value or the Error that prevented it (std::expected is C++23).
template <class T>
class Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit on purpose
  Result(Error error) : error_(std::move(error)) {}  // NOLINT
  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  T& value() { return *value_; }
  const T& value() const { return *value_; }
  T& operator*() { return *value_; }
  T* operator->() { return &*value_; }
  const Error& error() const { return error_; }

 private:
  std::optional<T> value_;
  Error error_;
};

}  // namespace panoptes::tracker
