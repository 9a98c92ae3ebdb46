#pragma once
// Fusion input built from the standard scenario, for benches that run the
// fusion core (bench_alarm_eval, bench_fusion_eval):
//   GroundTruthBoxes  the simulator's 2-D boxes with Gaussian pixel noise on
//                     every box edge; boxes with visibility below
//                     min_visibility are dropped, and each camera's walker id
//                     is offset (camera k: 1000 k + id) so it looks like a
//                     2-D track id; image velocity from the previous noisy foot.
//   Tracker           the 2-D tracker core (the site's tracker settings per
//                     camera, its calibration for person sizes) run live on
//                     the rendered frames.
// In both, a camera in its outage contributes nothing. Boxes cut by the
// image's edge go in as the node would send them: the fusion core leaves
// them out (their bottom is not the foot).
#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/geometry/camera_model.hpp"
#include "panoptes/fusion/types.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/tracker/tracker.hpp"

namespace panoptes::bench {

enum class FusionInput { GroundTruthBoxes, Tracker };

struct ObservationOptions {
  double noise_px = 1.0;        // ground-truth boxes: sigma per box edge, pixels
  double min_visibility = 0.5;  // ground-truth boxes: fewer visible are dropped
  std::uint32_t seed = 12345;
};

// The fusion camera models of a site's cameras; nullopt and `error` set when one is bad.
std::optional<std::vector<geometry::CameraModel>> cameraModels(const config::Site& site, std::string* error);

class ObservationSource {
 public:
  // nullopt and `error` set when a camera's calibration or tracker settings are bad.
  static std::optional<ObservationSource> create(const sim::World& world, FusionInput input,
                                                 ObservationOptions options, std::string* error);
  // Every camera's tracks of frame `frame` (frames in order, from 0).
  fusion::Observations observe(int frame);
  const std::vector<geometry::CameraModel>& cameras() const { return cameras_; }

 private:
  ObservationSource(const sim::World& world, FusionInput input, ObservationOptions options)
      : world_(&world), input_(input), options_(options), rng_(options.seed), noise_(0, options.noise_px) {}
  const sim::World* world_;
  FusionInput input_;
  ObservationOptions options_;
  std::vector<geometry::CameraModel> cameras_;
  std::vector<tracker::Tracker> trackers_;
  std::mt19937 rng_;
  std::normal_distribution<double> noise_;
  std::vector<std::map<std::uint32_t, cv::Point2d>> last_foot_;  // per camera, walker -> noisy foot
  cv::Mat bgr_;
};

// Fusion input of a run, frame after frame, in a binary file of this
// machine (the benches' own cache, --record / --replay: not a format to
// exchange). readObservations: nullopt at the end or on a frame cut short.
void writeObservations(std::ostream& out, const fusion::Observations& obs);
std::optional<fusion::Observations> readObservations(std::istream& in);
// `pattern` with "{scenario}" replaced by the scenario's name.
std::string withScenario(const std::string& pattern, const std::string& scenario);

// A bench run's --record / --replay files ({scenario} in the patterns): a
// replay is read instead of observing, a record written after each frame.
class Recording {
 public:
  // Opens `replay` when given, else `record` when given; nullopt and
  // `error` set when the file cannot be opened.
  static std::optional<Recording> open(const std::string& record, const std::string& replay,
                                       const std::string& scenario, std::string* error);
  bool replaying() const { return replay_.is_open(); }
  // Frame `frame`: the replay's next one, or source.observe(frame),
  // recorded; nullopt and `error` set when the replay ends before `frames`.
  std::optional<fusion::Observations> next(ObservationSource* source, int frame, int frames, std::string* error);

 private:
  std::string replay_file_;
  std::ifstream replay_;
  std::ofstream record_;
};

}  // namespace panoptes::bench
