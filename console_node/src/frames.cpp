#include "panoptes/console/frames.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "panoptes/common/frame_codec.hpp"

namespace panoptes::console {

namespace {

cv::Scalar trackColour(std::uint64_t id) {
  // A bright colour per id, stable across frames.
  static const cv::Scalar kColours[] = {{80, 200, 255}, {255, 160, 60}, {120, 255, 120}, {255, 90, 200},
                                        {90, 230, 230}, {200, 120, 255}, {60, 120, 255}, {230, 230, 90}};
  return kColours[id % (sizeof kColours / sizeof kColours[0])];
}

void drawTracks(cv::Mat& img, const msg::Tracks2D& tracks, double scale_x, double scale_y) {
  for (const auto& t : tracks.tracks()) {
    if (t.state() == msg::DELETED || t.state() == msg::TENTATIVE) continue;
    const cv::Rect box(static_cast<int>(std::lround(t.box().x() * scale_x)), static_cast<int>(std::lround(t.box().y() * scale_y)),
                       static_cast<int>(std::lround(t.box().w() * scale_x)), static_cast<int>(std::lround(t.box().h() * scale_y)));
    const cv::Scalar colour = trackColour(t.id());
    const bool coasting = t.state() == msg::COASTING;
    cv::rectangle(img, box, colour, coasting ? 1 : 2, cv::LINE_AA);
    const std::string label = "#" + std::to_string(t.id()) + (coasting ? " ~" : "");
    const cv::Point at(box.x, std::max(12, box.y - 4));
    cv::putText(img, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 3, cv::LINE_AA);
    cv::putText(img, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
  }
}

}  // namespace

void FrameStore::put(std::shared_ptr<const msg::Frame> frame, Nanos received_ns) {
  std::lock_guard lock(mutex_);
  Entry& e = cameras_[frame->camera_id()];
  e.frame = std::move(frame);
  e.received_ns = received_ns;
  e.cache.clear();
}

void FrameStore::putTracks(const msg::Tracks2D& tracks) {
  std::lock_guard lock(mutex_);
  const auto it = cameras_.find(tracks.camera_id());
  if (it == cameras_.end()) return;  // nobody watches this camera
  it->second.tracks = tracks;
}

std::uint64_t FrameStore::latestSeq(const std::string& camera) const {
  std::lock_guard lock(mutex_);
  const auto it = cameras_.find(camera);
  return it != cameras_.end() && it->second.frame ? it->second.frame->seq() : 0;
}

void FrameStore::forget(const std::string& camera) {
  std::lock_guard lock(mutex_);
  cameras_.erase(camera);
}

std::uint64_t FrameStore::encoded() const {
  std::lock_guard lock(mutex_);
  return encoded_;
}

std::optional<Picture> FrameStore::picture(const std::string& camera, int max_width, std::string* error) {
  std::shared_ptr<const msg::Frame> frame;
  msg::Tracks2D tracks;
  Nanos received = 0;
  {
    std::lock_guard lock(mutex_);
    const auto it = cameras_.find(camera);
    if (it == cameras_.end() || !it->second.frame) return std::nullopt;
    const auto cached = it->second.cache.find(max_width);
    if (cached != it->second.cache.end()) return cached->second;
    frame = it->second.frame;
    received = it->second.received_ns;
    // Tracks of this frame or, when they have not come yet, the latest.
    tracks = it->second.tracks;
  }
  // Decoding and encoding happen outside the lock: frames keep coming.
  cv::Mat img = decodeFrame(*frame, error);
  if (img.empty()) return std::nullopt;
  if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  cv::Mat out;
  if (max_width > 0 && img.cols > max_width) {
    const double f = static_cast<double>(max_width) / img.cols;
    cv::resize(img, out, cv::Size(max_width, std::max(1, static_cast<int>(std::lround(img.rows * f)))), 0, 0, cv::INTER_AREA);
  } else {
    out = img.clone();  // a raw frame's Mat points into the message: draw on a copy
  }
  const double sx = tracks.width() > 0 ? static_cast<double>(out.cols) / tracks.width() : static_cast<double>(out.cols) / img.cols;
  const double sy = tracks.height() > 0 ? static_cast<double>(out.rows) / tracks.height() : static_cast<double>(out.rows) / img.rows;
  drawTracks(out, tracks, sx, sy);
  std::vector<std::uint8_t> buf;
  if (!cv::imencode(".jpg", out, buf, {cv::IMWRITE_JPEG_QUALITY, quality_})) {
    if (error) *error = "JPEG encoding failed";
    return std::nullopt;
  }
  Picture p;
  p.jpeg = std::make_shared<const std::string>(buf.begin(), buf.end());
  p.seq = frame->seq();
  p.capture_ns = frame->capture_time_ns();
  p.received_ns = received;
  std::uint32_t drawn = 0;
  for (const auto& t : tracks.tracks()) drawn += t.state() == msg::CONFIRMED || t.state() == msg::COASTING ? 1 : 0;
  p.tracks = drawn;
  std::lock_guard lock(mutex_);
  ++encoded_;
  const auto it = cameras_.find(camera);
  if (it != cameras_.end() && it->second.frame == frame) it->second.cache[max_width] = p;  // still the latest
  return p;
}

std::optional<Nanos> Pacer::book(const std::string& viewer, const std::string& camera, Nanos now) {
  std::lock_guard lock(mutex_);
  Nanos& next = next_[{viewer, camera}];
  if (next > now + interval_) return std::nullopt;
  const Nanos at = std::max(next, now);
  next = at + interval_;
  return at - now;
}

void Pacer::prune(Nanos now, Nanos idle) {
  std::lock_guard lock(mutex_);
  for (auto it = next_.begin(); it != next_.end();) it = it->second < now - idle ? next_.erase(it) : std::next(it);
}

}  // namespace panoptes::console
