#include "panoptes/common/track_overlay.hpp"

#include <string>

#include <opencv2/imgproc.hpp>

namespace panoptes {

namespace {

// A track unreported for this many frames is forgotten (its id is not
// reused by the tracker, so this only bounds the memory).
constexpr std::uint64_t kForgetFrames = 150;

cv::Scalar colourOf(std::uint64_t id) {
  return {static_cast<double>((id * 67) % 256), static_cast<double>((id * 141) % 256),
          static_cast<double>((id * 211) % 256)};
}

}  // namespace

void TrackOverlay::draw(cv::Mat& bgr, const msg::Tracks2D& tracks) {
  ++frame_;
  for (const auto& t : tracks.tracks()) {
    if (t.state() == msg::DELETED) {
      paths_.erase(t.id());
      continue;
    }
    Path& path = paths_[t.id()];
    path.last_frame = frame_;
    if (max_path_ > 0) {
      path.points.emplace_back(cvRound(t.foot().x()), cvRound(t.foot().y()));
      while (path.points.size() > max_path_) path.points.pop_front();
    }
    if (t.state() != msg::CONFIRMED && t.state() != msg::COASTING) continue;
    const cv::Scalar colour = colourOf(t.id());
    const cv::Rect2d box(t.box().x(), t.box().y(), t.box().w(), t.box().h());
    cv::rectangle(bgr, box, colour, t.state() == msg::COASTING ? 1 : 2);
    for (std::size_t i = 1; i < path.points.size(); ++i) cv::line(bgr, path.points[i - 1], path.points[i], colour, 1);
    cv::putText(bgr, std::to_string(t.id()) + " " + msg::MatchMethod_Name(t.method()), box.tl() + cv::Point2d(0, -3),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, colour, 1);
  }
  for (auto it = paths_.begin(); it != paths_.end();)
    it = frame_ - it->second.last_frame > kForgetFrames ? paths_.erase(it) : std::next(it);
}

}  // namespace panoptes
