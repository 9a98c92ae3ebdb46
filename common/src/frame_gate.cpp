#include "panoptes/common/frame_gate.hpp"

#include <stdexcept>

#include "panoptes/common/clock_ahead.hpp"
#include "panoptes/geometry/camera_model.hpp"

namespace panoptes {

FrameShape siteFrameShape(const config::Camera& camera, const std::filesystem::path& site_dir) {
  cv::Size calibrated;
  if (camera.has_calibration()) {
    const auto& in = camera.calibration().intrinsics();
    if (in.width() > 0 && in.height() > 0) {
      calibrated = {static_cast<int>(in.width()), static_cast<int>(in.height())};
    } else if (camera.calibration().has_extrinsics()) {
      auto model = geometry::CameraModel::fromCalibration(camera.id(), camera.calibration(), site_dir);
      if (model) calibrated = model->imageSize();
    }
  }
  return frameShapeOf(camera, calibrated);
}

FrameGate::FrameGate(std::map<std::string, FrameShape> cameras, double max_clock_ahead_s, Nanos writer_hold_ns)
    : cameras_(std::move(cameras)), max_ahead_s_(max_clock_ahead_s), hold_(writer_hold_ns) {}

namespace {
std::map<std::string, FrameShape> shapesOf(const config::LoadedSite& site, const std::vector<std::string>& camera_ids) {
  std::map<std::string, FrameShape> shapes;
  for (const std::string& id : camera_ids) {
    const config::Camera* camera = config::findCamera(site.site, id);
    if (!camera) throw std::invalid_argument("FrameGate: '" + id + "' is not a camera of the site");
    shapes.emplace(id, siteFrameShape(*camera, site.dir));
  }
  return shapes;
}
}  // namespace

FrameGate::FrameGate(const config::LoadedSite& site, const std::vector<std::string>& camera_ids)
    : FrameGate(shapesOf(site, camera_ids), site.site.max_clock_ahead_s()) {}

std::string FrameGate::refuse(const char* reason, std::string why) {
  ++refusals_[reason];
  return why;
}

std::string FrameGate::admit(const msg::Frame& frame, std::string_view key, std::uint64_t writer, Nanos wall_now_ns,
                             Nanos steady_now_ns) {
  std::lock_guard lock(mutex_);
  const auto camera = cameras_.find(std::string(key));
  if (camera == cameras_.end()) return refuse("frames_camera", "frame under the key of '" + std::string(key) + "', not a camera taken here");
  if (frame.camera_id() != key)
    return refuse("frames_camera", "frame of camera '" + frame.camera_id() + "' under the key of '" + std::string(key) + "'");
  if (std::string why = checkFrameShape(frame, camera->second); !why.empty()) return refuse("frames_shape", std::move(why));
  if (std::string why = aheadOf(frame.capture_time_ns(), wall_now_ns, max_ahead_s_, "capture time"); !why.empty())
    return refuse("frames_ahead", std::move(why));
  // Last: only a frame otherwise good keeps its writer's hold alive.
  if (!hold_.admit(camera->first, writer, steady_now_ns))
    return refuse("frames_writer", "frame from another writer than the one that holds camera " + camera->first + "'s channel");
  return {};
}

std::map<std::string, std::uint64_t> FrameGate::refusals() const {
  std::lock_guard lock(mutex_);
  return refusals_;
}

std::uint64_t FrameGate::refused() const {
  std::lock_guard lock(mutex_);
  std::uint64_t n = 0;
  for (const auto& [reason, k] : refusals_) n += k;
  return n;
}

}  // namespace panoptes
