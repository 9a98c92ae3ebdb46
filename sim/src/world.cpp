// World: building from a Scenario, cameras, ground truth.
#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include <opencv2/calib3d.hpp>

#include "world_impl.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::sim {

namespace {

cv::Vec3d toVec(const config::Vec3& v) { return {v.x(), v.y(), v.z()}; }

// The calibration of a camera standing at `pose`, looking at its look_at
// point (image x axis horizontal, z up).
bool calibrationFromPose(const config::CameraPose& pose, config::Calibration* cal, std::string* error) {
  const cv::Vec3d c = toVec(pose.position());
  cv::Vec3d f = toVec(pose.look_at()) - c;
  if (cv::norm(f) < 1e-6) {
    *error = "camera_poses[" + pose.camera() + "]: look_at equals position";
    return false;
  }
  f = cv::normalize(f);
  const cv::Vec3d up(0, 0, 1);
  cv::Vec3d right = f.cross(up);
  if (cv::norm(right) < 1e-6) {
    *error = "camera_poses[" + pose.camera() + "]: looks straight up or down";
    return false;
  }
  right = cv::normalize(right);
  const cv::Vec3d down = f.cross(right);
  if (pose.hfov_deg() <= 1 || pose.hfov_deg() >= 170 || pose.width() == 0 || pose.height() == 0) {
    *error = "camera_poses[" + pose.camera() + "]: hfov_deg must be in (1, 170) and size > 0";
    return false;
  }
  const double width = pose.width(), height = pose.height();
  const double fx = 0.5 * width / std::tan(0.5 * pose.hfov_deg() * CV_PI / 180.0);
  cal->Clear();
  auto* in = cal->mutable_intrinsics();
  in->set_fx(fx);
  in->set_fy(fx);
  in->set_cx(0.5 * (width - 1));
  in->set_cy(0.5 * (height - 1));
  for (double d : pose.distortion()) in->add_distortion(d);
  in->set_width(pose.width());
  in->set_height(pose.height());
  // The pose is written as a Rodrigues vector: the camera model every reader
  // of the site builds from it is the one the world renders with.
  const cv::Matx33d r(right[0], right[1], right[2], down[0], down[1], down[2], f[0], f[1], f[2]);
  cv::Vec3d rvec;
  cv::Rodrigues(r, rvec);
  cv::Mat rm;
  cv::Rodrigues(rvec, rm);
  const cv::Vec3d t = -(cv::Matx33d(rm) * c);
  auto* ex = cal->mutable_extrinsics();
  for (int i = 0; i < 3; ++i) ex->add_rvec(rvec[i]);
  for (int i = 0; i < 3; ++i) ex->add_tvec(t[i]);
  return true;
}

}  // namespace

// --- World -----------------------------------------------------------------

World::World(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;
World::~World() = default;

std::optional<World> World::create(const config::Scenario& scenario, std::string* error) {
  std::string local_error;
  std::string* err = error != nullptr ? error : &local_error;
  auto impl = std::make_unique<Impl>();
  impl->scenario = scenario;
  config::Site& site = *impl->scenario.mutable_site();
  if (!(scenario.fps() > 0) || !(scenario.duration_s() > 0)) {
    *err = "scenario: fps and duration_s must be > 0";
    return std::nullopt;
  }
  if (!(site.area_max_x() > site.area_min_x()) || !(site.area_max_y() > site.area_min_y())) {
    *err = "site: area_max_x/y must be greater than area_min_x/y";
    return std::nullopt;
  }
  if (site.cameras_size() == 0) {
    *err = "site.cameras: the scenario has no camera";
    return std::nullopt;
  }
  impl->fps = scenario.fps();
  impl->frames = static_cast<int>(std::floor(scenario.duration_s() * scenario.fps() + 1e-9));
  impl->start_ns = scenario.start_time_ns();
  impl->noise_sigma = std::max(0.0, scenario.noise_sigma());
  impl->exposure_s = std::max(0.0, scenario.exposure_s());
  if (scenario.has_lighting()) {
    impl->has_lighting = true;
    impl->light_start_s = scenario.lighting().start_s();
    impl->light_end_s = std::max(scenario.lighting().end_s(), impl->light_start_s);
    impl->light_gain = scenario.lighting().gain();
  }

  std::set<std::string> pose_ids;
  for (const auto& pose : scenario.camera_poses()) {
    if (!pose_ids.insert(pose.camera()).second) {
      *err = "camera_poses: duplicate camera '" + pose.camera() + "'";
      return std::nullopt;
    }
    const bool known = std::any_of(site.cameras().begin(), site.cameras().end(),
                                   [&](const config::Camera& c) { return c.id() == pose.camera(); });
    if (!known) {
      *err = "camera_poses: camera '" + pose.camera() + "' is not in site.cameras";
      return std::nullopt;
    }
  }

  for (const auto& c : scenario.clutter()) {
    if (!(c.size_x() > 0) || !(c.size_y() > 0) || !(c.height() > 0)) {
      *err = "clutter[" + c.id() + "]: size_x, size_y and height must be > 0";
      return std::nullopt;
    }
    detail::ClutterBox b;
    b.centre = {c.x(), c.y()};
    b.half_x = 0.5 * c.size_x();
    b.half_y = 0.5 * c.size_y();
    b.height = c.height();
    b.cos_yaw = std::cos(c.yaw_deg() * CV_PI / 180.0);
    b.sin_yaw = std::sin(c.yaw_deg() * CV_PI / 180.0);
    b.color = c.has_color() ? cv::Vec3f(static_cast<float>(c.color().b()),
                                        static_cast<float>(c.color().g()),
                                        static_cast<float>(c.color().r()))
                            : cv::Vec3f(150, 150, 150);
    impl->clutter.push_back(b);
  }

  for (int i = 0; i < site.cameras_size(); ++i) {
    config::Camera* cam = site.mutable_cameras(i);
    const config::CameraPose* pose = nullptr;
    for (const auto& p : scenario.camera_poses())
      if (p.camera() == cam->id()) pose = &p;
    if (pose != nullptr && !calibrationFromPose(*pose, cam->mutable_calibration(), err)) return std::nullopt;
    const auto& in = cam->calibration().intrinsics();
    if (in.width() == 0 || in.height() == 0) {
      *err = "site.cameras[" + cam->id() +
             "]: needs a camera_poses entry or a calibration with intrinsics (fx, fy, cx, cy, "
             "width, height) and extrinsics (rvec or rotation, tvec)";
      return std::nullopt;
    }
    auto model = geometry::CameraModel::fromCalibration(cam->id(), cam->calibration());
    if (!model) {
      *err = "site.cameras[" + cam->id() + "]: " + model.error().str();
      return std::nullopt;
    }
    const geometry::CameraModel& m = *model;
    detail::CameraView view;
    view.model = m;
    if (pose != nullptr && pose->outage_end_s() > pose->outage_start_s()) {
      view.has_outage = true;
      view.outage_start_s = pose->outage_start_s();
      view.outage_end_s = pose->outage_end_s();
    }
    detail::buildView(impl->scenario, impl->clutter, &view);
    impl->models.push_back(m);
    impl->views.push_back(std::move(view));
  }

  if (!detail::buildTracks(scenario, impl->frames, impl->fps, &impl->tracks, err))
    return std::nullopt;
  impl->events = detail::computeEvents(site, impl->tracks, impl->fps);
  return World(std::move(impl));
}

int World::frameCount() const { return impl_->frames; }
double World::fps() const { return impl_->fps; }
std::int64_t World::startTimeNs() const { return impl_->start_ns; }
const config::Site& World::site() const { return impl_->scenario.site(); }
const config::Scenario& World::scenario() const { return impl_->scenario; }
const std::vector<geometry::CameraModel>& World::cameras() const { return impl_->models; }

std::optional<std::size_t> World::cameraIndex(const std::string& id) const {
  for (std::size_t i = 0; i < impl_->models.size(); ++i)
    if (impl_->models[i].id() == id) return i;
  return std::nullopt;
}

bool World::inOutage(std::size_t camera, int frame) const {
  const auto& v = impl_->views.at(camera);
  if (!v.has_outage) return false;
  const double t = frame / impl_->fps;
  return t >= v.outage_start_s && t < v.outage_end_s;
}

std::vector<WalkerState> World::walkers(int frame) const {
  std::vector<WalkerState> out;
  const auto& site = impl_->scenario.site();
  const bool in_range = frame >= 0 && frame < impl_->frames;
  for (const auto& tr : impl_->tracks) {
    WalkerState w;
    w.id = tr.id;
    w.height_m = tr.height_m;
    w.width_m = tr.width_m;
    if (in_range) {
      const auto f = static_cast<std::size_t>(frame);
      w.position = {tr.position[f].x, tr.position[f].y, 0};
      w.velocity = {tr.velocity[f].x, tr.velocity[f].y, 0};
      w.active = tr.active[f] != 0;
      w.present = w.active && insideArea(site, w.position.x, w.position.y);
    }
    out.push_back(w);
  }
  return out;
}

GroundTruthFrame World::groundTruth(int frame) const {
  GroundTruthFrame gt;
  gt.index = frame;
  gt.time_ns = frameTimeNs(impl_->start_ns, frame, impl_->fps);
  gt.walkers = walkers(frame);
  gt.boxes.resize(impl_->views.size());
  for (std::size_t c = 0; c < impl_->views.size(); ++c)
    impl_->rasterize(c, frame, nullptr, nullptr, &gt.boxes[c]);
  return gt;
}

void World::render(std::size_t camera, int frame, cv::Mat& bgr_out) const {
  impl_->rasterize(camera, frame, &bgr_out, nullptr, nullptr);
}

void World::render(std::size_t camera, int frame, cv::Mat& bgr_out,
                   std::vector<GroundTruthBox>* boxes) const {
  impl_->rasterize(camera, frame, &bgr_out, nullptr, boxes);
}

void World::renderIds(std::size_t camera, int frame, cv::Mat& ids_out) const {
  impl_->rasterize(camera, frame, nullptr, &ids_out, nullptr);
}

std::vector<ExpectedEvent> World::expectedEvents() const { return impl_->events; }

double World::Impl::gainAt(double t) const {
  if (!has_lighting || t <= light_start_s) return 1.0;
  if (t >= light_end_s) return light_gain;
  const double a = (t - light_start_s) / (light_end_s - light_start_s);
  return 1.0 + a * (light_gain - 1.0);
}

}  // namespace panoptes::sim
