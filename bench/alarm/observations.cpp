#include "observations.hpp"

#include <istream>
#include <ostream>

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

std::string withScenario(const std::string& pattern, const std::string& scenario) {
  const auto at = pattern.find("{scenario}");
  return at == std::string::npos ? pattern : pattern.substr(0, at) + scenario + pattern.substr(at + 10);
}

namespace {

constexpr std::uint32_t kMaxItems = 1 << 16;  // a count beyond it is a corrupt file, not a frame

template <typename T>
void put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof v);
}
template <typename T>
bool get(std::istream& in, T* v) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(v), sizeof *v));
}
void putFloats(std::ostream& out, const std::vector<float>& v) {
  put(out, static_cast<std::uint32_t>(v.size()));
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
}
bool getFloats(std::istream& in, std::vector<float>* v) {
  std::uint32_t n = 0;
  if (!get(in, &n) || n > kMaxItems) return false;
  v->resize(n);
  return static_cast<bool>(in.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(float))));
}

}  // namespace

void writeObservations(std::ostream& out, const fusion::Observations& obs) {
  put(out, static_cast<std::uint32_t>(obs.size()));
  for (const fusion::CameraTracks& f : obs) {
    put(out, static_cast<std::uint32_t>(f.camera_id.size()));
    out.write(f.camera_id.data(), static_cast<std::streamsize>(f.camera_id.size()));
    put(out, f.frame_seq);
    put(out, f.capture_time_ns);
    put(out, static_cast<std::uint32_t>(f.tracks.size()));
    for (const fusion::Track2D& t : f.tracks) {
      put(out, t.id);
      for (double v : {t.box.x, t.box.y, t.box.width, t.box.height, t.foot.x, t.foot.y, t.velocity.x, t.velocity.y,
                       t.score})
        put(out, v);
      put(out, static_cast<int>(t.state));
      putFloats(out, t.appearance.upper);
      putFloats(out, t.appearance.lower);
      put(out, t.appearance.weight);
    }
  }
}

std::optional<fusion::Observations> readObservations(std::istream& in) {
  std::uint32_t cameras = 0;
  if (!get(in, &cameras) || cameras > kMaxItems) return std::nullopt;
  fusion::Observations obs(cameras);
  for (fusion::CameraTracks& f : obs) {
    std::uint32_t n = 0, tracks = 0;
    if (!get(in, &n) || n > kMaxItems) return std::nullopt;
    f.camera_id.resize(n);
    in.read(f.camera_id.data(), n);
    if (!get(in, &f.frame_seq) || !get(in, &f.capture_time_ns) || !get(in, &tracks) || tracks > kMaxItems)
      return std::nullopt;
    f.tracks.resize(tracks);
    for (fusion::Track2D& t : f.tracks) {
      int state = 0;
      bool ok = get(in, &t.id);
      for (double* v : {&t.box.x, &t.box.y, &t.box.width, &t.box.height, &t.foot.x, &t.foot.y, &t.velocity.x,
                        &t.velocity.y, &t.score})
        ok = ok && get(in, v);
      ok = ok && get(in, &state) && getFloats(in, &t.appearance.upper) && getFloats(in, &t.appearance.lower) &&
           get(in, &t.appearance.weight);
      if (!ok) return std::nullopt;
      t.state = static_cast<fusion::TrackState>(state);
    }
  }
  return obs;
}

std::optional<Recording> Recording::open(const std::string& record, const std::string& replay,
                                         const std::string& scenario, std::string* error) {
  Recording r;
  if (!replay.empty()) {
    r.replay_file_ = withScenario(replay, scenario);
    r.replay_.open(r.replay_file_, std::ios::binary);
    if (!r.replay_) {
      *error = "--replay " + r.replay_file_ + ": cannot open";
      return std::nullopt;
    }
  } else if (!record.empty()) {
    const std::string file = withScenario(record, scenario);
    r.record_.open(file, std::ios::binary);
    if (!r.record_) {
      *error = "--record " + file + ": cannot write";
      return std::nullopt;
    }
  }
  return r;
}

std::optional<fusion::Observations> Recording::next(ObservationSource* source, int frame, int frames,
                                                    std::string* error) {
  if (replaying()) {
    auto obs = readObservations(replay_);
    if (!obs)
      *error = "--replay " + replay_file_ + ": ends at frame " + std::to_string(frame) + " of " + std::to_string(frames);
    return obs;
  }
  fusion::Observations obs = source->observe(frame);
  if (record_.is_open()) writeObservations(record_, obs);
  return obs;
}

}  // namespace panoptes::bench
