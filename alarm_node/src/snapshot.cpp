#include "panoptes/alarm/snapshot.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "panoptes/common/frame_codec.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::alarm {

std::string FrameStore::put(std::shared_ptr<const msg::Frame> frame, std::int64_t now_ns) {
  if (!frame || !wants(frame->camera_id())) return {};
  std::string why = aheadOf(frame->capture_time_ns(), now_ns, max_ahead_s_, "capture time");
  std::lock_guard lock(mutex_);
  if (!why.empty()) {
    ++refused_ahead_;
    return why;
  }
  auto& held = latest_[frame->camera_id()];
  if (!held || frame->capture_time_ns() >= held->capture_time_ns()) held = std::move(frame);
  return {};
}

std::uint64_t FrameStore::refusedAhead() const {
  std::lock_guard lock(mutex_);
  return refused_ahead_;
}

std::shared_ptr<const msg::Frame> FrameStore::latest(const std::string& camera_id) const {
  std::lock_guard lock(mutex_);
  const auto it = latest_.find(camera_id);
  return it != latest_.end() ? it->second : nullptr;
}

SnapshotCutter SnapshotCutter::create(const config::Site& site, SnapshotOptions options,
                                      std::vector<std::string>* errors) {
  SnapshotCutter c;
  c.options_ = options;
  for (const config::Camera& cam : site.cameras()) {
    if (!cam.has_calibration() || !cam.calibration().has_extrinsics()) continue;
    auto model = geometry::CameraModel::fromCalibration(cam.id(), cam.calibration());
    if (!model) {
      errors->push_back("camera " + cam.id() + ": " + model.error().str());
      continue;
    }
    c.models_.emplace(cam.id(), std::move(*model));
  }
  return c;
}

std::set<std::string> SnapshotCutter::cameras() const {
  std::set<std::string> out;
  for (const auto& [id, m] : models_) out.insert(id);
  return out;
}

std::optional<cv::Rect> SnapshotCutter::boxIn(const std::string& camera, const SnapshotTarget& target, int width,
                                              int height) const {
  const auto found = models_.find(camera);
  if (found == models_.end() || width <= 0 || height <= 0) return std::nullopt;
  const geometry::CameraModel& m = found->second;
  // The calibration's image size, or the frame's when the calibration has none.
  const cv::Size calib = m.imageSize().area() > 0 ? m.imageSize() : cv::Size(width, height);
  const double sx = static_cast<double>(width) / calib.width, sy = static_cast<double>(height) / calib.height;
  const double h = target.height_m > 0 ? target.height_m : options_.default_height_m;
  const double r = options_.radius_m;
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const double dz : {0.0, h})
    for (const double dx : {-r, r})
      for (const double dy : {-r, r}) {
        const auto p = m.project({target.position.x + dx, target.position.y + dy, target.position.z + dz});
        if (!p) return std::nullopt;  // part of the body is behind the camera
        x0 = std::min(x0, p->x * sx);
        x1 = std::max(x1, p->x * sx);
        y0 = std::min(y0, p->y * sy);
        y1 = std::max(y1, p->y * sy);
      }
  const double mx = (x1 - x0) * options_.margin, my = (y1 - y0) * options_.margin;
  const cv::Rect2d padded(x0 - mx, y0 - my, (x1 - x0) + 2 * mx, (y1 - y0) + 2 * my);
  const cv::Rect2d inside = padded & cv::Rect2d(0, 0, width, height);
  const cv::Rect box(static_cast<int>(std::floor(inside.x)), static_cast<int>(std::floor(inside.y)),
                     static_cast<int>(std::floor(inside.width)), static_cast<int>(std::floor(inside.height)));
  if (box.width < options_.min_size_px || box.height < options_.min_size_px) return std::nullopt;
  return box;
}

std::optional<SnapshotCut> SnapshotCutter::cut(const SnapshotTarget& target, const FrameStore& frames) const {
  std::shared_ptr<const msg::Frame> best_frame;
  cv::Rect best_box;
  std::string best_camera;
  const auto max_age_ns = fromSeconds(options_.max_age_s);
  for (const std::string& cam : target.cameras) {
    auto frame = frames.latest(cam);
    if (!frame || std::llabs(frame->capture_time_ns() - target.time_ns) > max_age_ns) continue;
    const auto box = boxIn(cam, target, static_cast<int>(frame->width()), static_cast<int>(frame->height()));
    if (box && box->area() > best_box.area()) {
      best_frame = std::move(frame);
      best_box = *box;
      best_camera = cam;
    }
  }
  if (!best_frame) return std::nullopt;
  const cv::Mat image = decodeFrame(*best_frame);
  if (image.empty() || image.cols != static_cast<int>(best_frame->width()) ||
      image.rows != static_cast<int>(best_frame->height())) {
    return std::nullopt;
  }
  std::vector<unsigned char> jpeg;
  if (!cv::imencode(".jpg", image(best_box), jpeg, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality})) {
    return std::nullopt;
  }
  return SnapshotCut{best_camera, std::string(jpeg.begin(), jpeg.end()), best_box};
}

}  // namespace panoptes::alarm
