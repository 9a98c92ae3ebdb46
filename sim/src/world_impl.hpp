#pragma once
// Internals of the World: what is precomputed once from the Scenario.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/sim/world.hpp"

namespace panoptes::sim::detail {

// splitmix64: the only source of pseudo-randomness, always seeded by the
// scenario seed mixed with what the value is for.
inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
inline std::uint64_t mix(std::uint64_t a, std::uint64_t b) { return mix(a ^ mix(b)); }
inline std::uint64_t mix(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return mix(mix(a, b), c);
}
// Uniform in [0, 1) from a hash.
inline double unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

// A camera with everything needed to render it fast.
struct CameraView {
  geometry::CameraModel model;
  cv::Vec3d centre;                 // world
  std::vector<cv::Vec3f> rays;      // per pixel, unit direction in the world
  cv::Mat background;               // CV_8UC3: ground and clutter, static
  std::vector<float> static_depth;  // per pixel, distance along the ray to ground/clutter
  bool has_outage = false;
  double outage_start_s = 0;
  double outage_end_s = 0;
};

enum class Pattern { kPlain, kHStripes, kVStripes, kChecks };

struct WalkerLook {
  cv::Vec3f shirt, trousers, stripe, hair, skin;  // BGR 0..255
  Pattern pattern = Pattern::kPlain;
};

// Per-frame state of one walker, precomputed for every frame.
struct WalkerTrack {
  std::uint32_t id = 0;
  double height_m = 1.75;
  double width_m = 0.5;
  WalkerLook look;
  std::vector<cv::Point2d> position;  // per frame, metres
  std::vector<cv::Point2d> velocity;  // per frame, m/s
  std::vector<cv::Point2d> heading;   // per frame, unit vector
  std::vector<std::uint8_t> active;   // per frame
};

struct ClutterBox {
  cv::Point2d centre;
  double half_x = 0, half_y = 0, height = 0;
  double cos_yaw = 1, sin_yaw = 0;
  cv::Vec3f color;  // BGR
};


// Builds the walkers' tracks; false and `error` on a bad walker.
bool buildTracks(const config::Scenario& s, int frames, double fps,
                 std::vector<WalkerTrack>* tracks, std::string* error);
// Expected events from the tracks and the site's zones, tripwires and rules.
std::vector<ExpectedEvent> computeEvents(const config::Site& site,
                                         const std::vector<WalkerTrack>& tracks, double fps);
// Precomputes rays, background and static depth of a camera.
void buildView(const config::Scenario& s, const std::vector<ClutterBox>& clutter, CameraView* view);

}  // namespace panoptes::sim::detail

namespace panoptes::sim {

struct World::Impl {
  config::Scenario scenario;  // with calibration filled in
  int frames = 0;
  double fps = 15;
  std::int64_t start_ns = 0;
  std::vector<geometry::CameraModel> models;
  std::vector<detail::CameraView> views;
  std::vector<detail::ClutterBox> clutter;
  std::vector<detail::WalkerTrack> tracks;
  std::vector<ExpectedEvent> events;

  double noise_sigma = 0;
  double exposure_s = 0;
  bool has_lighting = false;
  double light_start_s = 0, light_end_s = 0, light_gain = 1;

  double gainAt(double t) const;
  // The one rendering pass: any of bgr / ids / boxes may be null.
  void rasterize(std::size_t camera, int frame, cv::Mat* bgr, cv::Mat* ids,
                 std::vector<GroundTruthBox>* boxes) const;
};

}  // namespace panoptes::sim
