#include "observations.hpp"

#include "panoptes/common/config.hpp"
#include "panoptes/tracker/geometry.hpp"

namespace panoptes::bench {

std::optional<std::vector<geometry::CameraModel>> cameraModels(const config::Site& site, std::string* error) {
  std::vector<geometry::CameraModel> out;
  for (const auto& cam : site.cameras()) {
    auto model = geometry::CameraModel::fromCalibration(cam.id(), cam.calibration());
    if (!model) {
      *error = model.error().str();
      return std::nullopt;
    }
    out.push_back(*model);
  }
  return out;
}

std::optional<ObservationSource> ObservationSource::create(const sim::World& world, FusionInput input,
                                                           ObservationOptions options, std::string* error) {
  ObservationSource source(world, input, options);
  auto models = cameraModels(world.site(), error);
  if (!models) return std::nullopt;
  source.cameras_ = std::move(*models);
  source.last_foot_.resize(source.cameras_.size());
  if (input == FusionInput::Tracker) {
    for (int c = 0; c < world.site().cameras_size(); ++c) {
      const auto& cam = world.site().cameras(c);
      // As tracker_node runs it: with the camera's calibration.
      const config::TrackerConfig settings = config::trackerFor(world.site(), cam);
      tracker::PersonSize person;
      if (settings.use_geometry())
        person = tracker::personSizeFrom(source.cameras_[static_cast<std::size_t>(c)], settings.person_height_m(),
                                         settings.person_width_m());
      auto made = tracker::Tracker::create(settings, {}, std::move(person));
      if (!made.ok()) {
        *error = cam.id() + ": tracker: " + made.error().str();
        return std::nullopt;
      }
      source.trackers_.push_back(std::move(made.value()));
    }
  }
  return source;
}

fusion::Observations ObservationSource::observe(int f) {
  const sim::GroundTruthFrame gt = world_->groundTruth(f);
  fusion::Observations obs;
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    if (world_->inOutage(c, f)) continue;
    fusion::CameraTracks frame;
    frame.camera_id = cameras_[c].id();
    frame.capture_time_ns = gt.time_ns;
    frame.frame_seq = static_cast<std::uint64_t>(f);
    if (input_ == FusionInput::Tracker) {
      world_->render(c, f, bgr_);
      for (const tracker::Track& t : trackers_[c].update(bgr_, gt.time_ns)) {
        fusion::Track2D x;
        x.id = t.id;
        x.box = t.box;
        x.foot = t.foot;
        x.velocity = t.velocity;
        x.score = t.score;
        x.state = static_cast<fusion::TrackState>(t.state);  // same numbers (tracks2d.proto)
        x.appearance = t.look;  // as tracker_node publishes it
        frame.tracks.push_back(x);
      }
    } else {
      for (const auto& box : gt.boxes[c]) {
        if (box.visibility < options_.min_visibility) continue;
        fusion::Track2D t;
        t.id = 1000 * (c + 1) + box.walker_id;
        const double x0 = box.x + noise_(rng_), x1 = box.x + box.w + noise_(rng_);
        const double y0 = box.y + noise_(rng_), y1 = box.y + box.h + noise_(rng_);
        t.box = {x0, y0, x1 - x0, y1 - y0};
        t.foot = {(x0 + x1) / 2, y1};
        auto& prev = last_foot_[c];
        if (auto p = prev.find(box.walker_id); p != prev.end()) t.velocity = (t.foot - p->second) * world_->fps();
        prev[box.walker_id] = t.foot;
        t.state = fusion::TrackState::kConfirmed;
        frame.tracks.push_back(t);
      }
    }
    obs.push_back(std::move(frame));
  }
  return obs;
}

}  // namespace panoptes::bench
