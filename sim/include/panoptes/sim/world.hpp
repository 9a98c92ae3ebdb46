#pragma once
// The synthetic multi-view world (docs/architecture.md, Synthetic multi-view world):
// a deterministic scene seen by N calibrated cameras, with ground truth.
//
// A World is built once from a Scenario and is then read-only: every query
// is a pure function of (scenario, frame index, camera), so the same seed
// gives byte-identical frames. No clock is read and no global RNG is used.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/config/scenario.pb.h"
#include "panoptes/geometry/camera_model.hpp"

namespace panoptes::sim {

struct WalkerState {
  std::uint32_t id = 0;
  cv::Point3d position;  // foot point, metres, z = 0
  cv::Point3d velocity;  // m/s
  double height_m = 0;
  double width_m = 0;    // shoulder width (body diameter), metres
  bool present = false;  // inside the area this frame
  bool active = false;   // in the scene at all this frame (may be outside the area)
};

// The 3-D extent a walker is drawn from, metres relative to its foot point
// (z up): legs (an upright cylinder), torso (a cylinder with a flat top) and
// head (a sphere). Ground-truth boxes are the box around its projection.
struct WalkerShape {
  double leg_r = 0, leg_top = 0;                       // legs: radius, z in [0, leg_top]
  double torso_r = 0, torso_bottom = 0, torso_top = 0;  // torso: radius, z range
  double head_r = 0, head_z = 0;                       // head: radius, centre height
};
WalkerShape walkerShape(double height_m, double width_m);

struct GroundTruthBox {
  std::uint32_t walker_id = 0;
  // Pixels, clipped to the image, 0-based with pixel centres at integers
  // (OpenCV's convention): the box around the projected 3-D extent. A
  // cv::boundingRect of drawn pixels [x, x + w) spans [x - 0.5, x + w - 0.5].
  double x = 0, y = 0, w = 0, h = 0;
  // 0..1: fraction of the walker not hidden by others or clutter and not
  // off-image (from per-pixel ownership).
  double visibility = 0;
};

struct GroundTruthFrame {
  int index = 0;               // from 0
  std::int64_t time_ns = 0;    // capture time: scenario start + index / fps
  std::vector<WalkerState> walkers;                 // every walker of the scenario
  std::vector<std::vector<GroundTruthBox>> boxes;   // per camera, same order as cameras()
};

// What a correct system should report. Kinds: "zone_enter", "zone_exit",
// "tripwire", "loitering", "running". Tripwire direction: a point is on the
// LEFT of tripwire a->b when cross(b - a, p - a) > 0 (z up); crossing from
// left to right is "a_to_b", from right to left "b_to_a".
struct ExpectedEvent {
  double time_s = 0;           // seconds from scenario start, when the condition starts
  std::string kind;
  std::uint32_t walker_id = 0;
  std::string where;           // zone or tripwire id ("" for running outside zones)
  std::string direction;       // tripwire: "a_to_b" / "b_to_a"
  std::string rule_id;         // the site rule that must fire for it, "" if none
  cv::Point3d position;        // walker foot point at time_s
};

class World {
 public:
  // Builds the world. On a bad scenario returns nullopt and, if `error` is
  // given, a message naming the field.
  static std::optional<World> create(const config::Scenario& scenario, std::string* error);

  int frameCount() const;
  double fps() const;
  std::int64_t startTimeNs() const;
  // The scenario's site, with every camera's calibration filled in exactly.
  const config::Site& site() const;
  // The scenario as given, with the site's calibration filled in.
  const config::Scenario& scenario() const;
  // Every camera of the site, in its order: the calibration of site(), as
  // every reader of that site builds it.
  const std::vector<geometry::CameraModel>& cameras() const;
  // Index of the camera with this id, nullopt if none.
  std::optional<std::size_t> cameraIndex(const std::string& id) const;

  GroundTruthFrame groundTruth(int frame) const;
  // Only the walkers' states of groundTruth(frame) (no rendering).
  std::vector<WalkerState> walkers(int frame) const;
  // Renders camera `camera` at frame `frame` into bgr_out (CV_8UC3,
  // reallocated only if its size or type differs).
  void render(std::size_t camera, int frame, cv::Mat& bgr_out) const;
  // render() and that camera's ground-truth boxes in one pass.
  void render(std::size_t camera, int frame, cv::Mat& bgr_out,
              std::vector<GroundTruthBox>* boxes) const;
  // Per-pixel owner of the last render: 0 = background or clutter,
  // walker index + 1 otherwise (CV_16UC1).
  void renderIds(std::size_t camera, int frame, cv::Mat& ids_out) const;
  // The camera delivers no frames at this frame (scenario outage interval).
  bool inOutage(std::size_t camera, int frame) const;

  std::vector<ExpectedEvent> expectedEvents() const;

  World(World&&) noexcept;
  World& operator=(World&&) noexcept;
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  ~World();

  struct Impl;

 private:
  explicit World(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Whether ground point (x, y) lies in the site's area: where walkers are
// "present" in the ground truth.
inline bool insideArea(const config::Site& site, double x, double y) {
  return x >= site.area_min_x() && x <= site.area_max_x() && y >= site.area_min_y() && y <= site.area_max_y();
}

// The built-in standard scenario (deploy/scenarios/standard.pbtxt, embedded
// at build time so no file is needed at run time).
config::Scenario standardScenario();
// "standard" (the built-in one) or a scenario file (text format); nullopt
// and the file's diagnostics (file:line:column: field: message) when it
// cannot be read or parsed.
std::optional<config::Scenario> scenarioFrom(const std::string& name_or_file, std::string* error);

}  // namespace panoptes::sim
