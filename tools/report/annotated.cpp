// A camera's annotated frames for the mosaic and `panoptes_report
// annotate`: drawn from its recording (<camera>.rec, tracker_node --record)
// with the one track overlay, or read from a video the tracker annotated
// live (<camera>.annotated.avi, tracker_node --annotate).
#include <opencv2/imgproc.hpp>

#include "panoptes/common/frame_codec.hpp"
#include "report.hpp"

namespace panoptes::report {

std::filesystem::path recordingPath(const Run& run, const std::string& camera) {
  return run.dir / (camera + ".rec");
}

std::filesystem::path annotatedPath(const Run& run, const std::string& camera) {
  return run.dir / (camera + ".annotated.avi");
}

AnnotatedFrames::AnnotatedFrames(const Run& run, const std::string& camera, bool prefer_recording) : camera_(camera) {
  const auto rec = recordingPath(run, camera);
  const auto avi = annotatedPath(run, camera);
  std::error_code ec;
  if (prefer_recording && std::filesystem::exists(rec, ec)) {
    path_ = rec.string();
    std::string error;
    reader_ = RecordingReader::open(rec, &error);
    if (!reader_) {
      why_ = error;
      return;
    }
    std::size_t max_path = 300;
    if (const config::Camera* c = config::findCamera(run.site.site, camera))
      max_path = static_cast<std::size_t>(std::max(0, config::trackerFor(run.site.site, *c).max_path()));
    overlay_ = TrackOverlay(max_path);
    // The first frame tells the size and rate.
    if (!readRecorded(pending_)) {
      why_ = "recording holds no frame" + (reader_->problems().empty() ? "" : " (" + reader_->problems() + ")");
      reader_.reset();
      return;
    }
    size_ = pending_.size();
    open_ = true;
    return;
  }
  path_ = avi.string();
  if (!std::filesystem::exists(avi, ec)) {
    path_ = (prefer_recording ? rec : avi).string();
    why_ = "no recording or video (file missing)";
  } else if (!capture_.open(path_, cv::CAP_FFMPEG) || !capture_.isOpened()) {
    why_ = "video unreadable";
  } else {
    size_ = cv::Size(static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH)),
                     static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT)));
    fps_ = capture_.get(cv::CAP_PROP_FPS);
    open_ = size_.width > 0 && size_.height > 0;
    if (!open_) why_ = "video has no frame size";
  }
}

// The next intact frame of the recording, drawn on; frames whose JPEG does
// not decode are skipped and counted.
bool AnnotatedFrames::readRecorded(cv::Mat& out) {
  while (auto r = reader_->next()) {
    std::string error;
    cv::Mat image = decodeFrame(r->frame(), &error);
    if (image.empty()) {
      ++undecodable_;
      continue;
    }
    if (fps_ <= 0 && r->frame().nominal_fps() > 0 && r->frame().nominal_fps() < 1000) fps_ = r->frame().nominal_fps();
    if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
    overlay_.draw(image, r->tracks());
    out = image;
    return true;
  }
  return false;
}

bool AnnotatedFrames::next(cv::Mat& out) {
  if (!open_) return false;
  if (reader_) {
    if (!pending_.empty()) {
      out = pending_;
      pending_.release();
      return true;
    }
    return readRecorded(out);
  }
  return capture_.read(out) && !out.empty();
}

std::string AnnotatedFrames::problems() const {
  std::string p = reader_ ? reader_->problems() : "";
  if (undecodable_ > 0)
    p += (p.empty() ? "" : "; ") + std::to_string(undecodable_) + " frame(s) whose JPEG does not decode skipped";
  return p;
}

std::optional<VideoInfo> writeAnnotated(Run& run, const std::string& camera, const std::filesystem::path& out) {
  AnnotatedFrames in(run, camera, true);
  if (!in.open()) {
    run.notes.push_back("annotate: camera '" + camera + "': " + in.why() + " (" + in.path() + ")");
    return std::nullopt;
  }
  const double fps = in.fps() > 0 ? in.fps() : 15;
  cv::VideoWriter writer = openVideo(out, fps, in.size());
  if (!writer.isOpened()) {
    run.notes.push_back("annotate: cannot write " + out.string());
    return std::nullopt;
  }
  VideoInfo info{out.string(), 0, in.size().width, in.size().height, fps};
  cv::Mat frame;
  while (in.next(frame)) {
    if (frame.size() != in.size()) cv::resize(frame, frame, in.size());
    writer.write(frame);
    ++info.frames;
  }
  if (!in.problems().empty()) run.notes.push_back("annotate: camera '" + camera + "': " + in.problems());
  return info;
}

}  // namespace panoptes::report
