// The mosaic: every camera's annotated frames (its recording drawn on, or
// the video tracker_node --annotate wrote) in one grid, frame index by
// frame index.
#include <cmath>
#include <memory>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "report.hpp"

namespace panoptes::report {

namespace {

struct Input {
  std::string camera;
  std::unique_ptr<AnnotatedFrames> frames_in;
  bool open = false;
  bool ended = false;
  int frames = 0;
  cv::Mat last;
  std::string why;  // why there is no picture
  cv::VideoWriter own;  // per_camera: this camera's annotated video
};

void label(cv::Mat& tile, const std::string& text, int line, const cv::Scalar& colour = {255, 255, 255}) {
  const cv::Point at(8, 20 + 20 * line);
  cv::putText(tile, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 3, cv::LINE_AA);
  cv::putText(tile, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.55, colour, 1, cv::LINE_AA);
}

}  // namespace

std::optional<VideoInfo> writeMosaic(Run& run, const std::filesystem::path& out, bool per_camera) {
  std::vector<Input> in(run.cameras.size());
  cv::Size tile;
  double fps = 0;
  for (std::size_t i = 0; i < run.cameras.size(); ++i) {
    Input& x = in[i];
    x.camera = run.cameras[i];
    x.frames_in = std::make_unique<AnnotatedFrames>(run, x.camera, true);
    x.open = x.frames_in->open();
    x.why = x.frames_in->why();
    if (x.open && tile.empty()) {
      tile = x.frames_in->size();
      fps = x.frames_in->fps();
    }
    if (!x.open) {
      run.notes.push_back("mosaic: camera '" + x.camera + "': " + x.why + " (" + x.frames_in->path() +
                          "); its tile is blank");
    } else if (per_camera) {
      const double own_fps = x.frames_in->fps() > 0 ? x.frames_in->fps() : 15;
      x.own = openVideo(annotatedPath(run, x.camera), own_fps, x.frames_in->size());
      if (!x.own.isOpened()) run.notes.push_back("annotate: cannot write " + annotatedPath(run, x.camera).string());
    }
  }
  if (tile.width <= 0 || tile.height <= 0) {
    run.notes.push_back("mosaic: no camera video could be read; no mosaic written");
    return std::nullopt;
  }
  if (!(fps > 0 && fps < 1000)) fps = 15;
  const int n = static_cast<int>(in.size());
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const int rows = (n + cols - 1) / cols;
  const cv::Size size(cols * tile.width, rows * tile.height);
  cv::VideoWriter writer = openVideo(out, fps, size);
  if (!writer.isOpened()) {
    run.notes.push_back("mosaic: cannot write " + out.string());
    return std::nullopt;
  }
  VideoInfo info{out.string(), 0, size.width, size.height, fps};
  cv::Mat canvas(size, CV_8UC3), frame;
  for (int index = 0;; ++index) {
    bool any = false;
    for (auto& x : in) {
      if (!x.open || x.ended) continue;
      if (x.frames_in->next(frame)) {
        if (x.own.isOpened()) x.own.write(frame);
        if (frame.size() != tile) cv::resize(frame, frame, tile);
        if (frame.type() != CV_8UC3) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
        x.last = frame.clone();
        ++x.frames;
        any = true;
      } else {
        x.ended = true;
      }
    }
    if (!any) break;
    canvas.setTo(cv::Scalar(0, 0, 0));
    for (int i = 0; i < n; ++i) {
      Input& x = in[static_cast<std::size_t>(i)];
      cv::Mat t = canvas(cv::Rect((i % cols) * tile.width, (i / cols) * tile.height, tile.width, tile.height));
      if (!x.last.empty()) {
        if (x.ended) {
          x.last.convertTo(t, -1, 0.4);  // dimmed: this camera's video is over
          label(t, x.camera + ": video ended at frame " + std::to_string(x.frames), 1, {80, 80, 255});
        } else {
          x.last.copyTo(t);
        }
        label(t, x.camera + "  frame " + std::to_string(x.frames - 1), 0);
      } else {
        label(t, x.camera + ": " + (x.why.empty() ? std::string("no frames") : x.why), 0, {80, 80, 255});
      }
    }
    writer.write(canvas);
    ++info.frames;
  }
  writer.release();
  for (auto& x : in) {
    if (x.own.isOpened()) x.own.release();
    if (x.frames_in && !x.frames_in->problems().empty())
      run.notes.push_back("mosaic: camera '" + x.camera + "': " + x.frames_in->problems() + " (" +
                          x.frames_in->path() + ")");
  }
  int longest = 0;
  for (const auto& x : in) longest = std::max(longest, x.frames);
  for (const auto& x : in)
    if (x.open && x.frames < longest)
      run.notes.push_back("mosaic: camera '" + x.camera + "': its video has " + std::to_string(x.frames) + " frame(s), " +
                          std::to_string(longest - x.frames) +
                          " fewer than the longest (frames the tracker dropped, a late start or a cut-short file); "
                          "its tile holds the last frame, dimmed");
  return info;
}

}  // namespace panoptes::report
