#pragma once
// Writing a World to disk as a dataset (used by panoptes_dataset):
//
//   DIR/site.pbtxt         the Site with the exact calibration; each camera's
//                          source is its video file (relative path)
//   DIR/<cam>/video.avi    MJPG (or video.mp4 with --format mp4, mp4v)
//   DIR/<cam>/gt/gt.txt    MOTChallenge: frame (from 1), id, x, y, w, h,
//                          conf = 1, class = 1, visibility
//   DIR/<cam>/seqinfo.ini  MOTChallenge sequence info
//   DIR/world.csv          frame (from 1, as gt.txt), time_s, walker_id, x, y,
//                          z, vx, vy, present; one row per walker in the scene
//   DIR/events.jsonl       one ExpectedEvent per line as JSON

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "panoptes/sim/world.hpp"

namespace cv {
class VideoWriter;
}

namespace panoptes::sim {

class DatasetWriter {
 public:
  // format: "avi" (MJPG) or "mp4".
  DatasetWriter(const World& world, std::filesystem::path dir, std::string format);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Creates the folders and opens every output; false with a message
  // naming the path that could not be written.
  bool open(std::string* error);
  // Renders and writes frame `frame` (0-based) of every camera.
  bool writeFrame(int frame, std::string* error);
  // Writes site.pbtxt, seqinfo.ini and events.jsonl and closes everything.
  bool finish(std::string* error);

 private:
  const World& world_;
  std::filesystem::path dir_;
  std::string format_;
  std::vector<std::unique_ptr<cv::VideoWriter>> videos_;
  std::vector<std::ofstream> gt_;
  std::ofstream world_csv_;
  std::vector<cv::Mat> frames_;                      // per camera
  std::vector<std::vector<GroundTruthBox>> boxes_;   // per camera
  int frames_written_ = 0;
};

// The event as one line of JSON (no trailing newline).
std::string toJson(const ExpectedEvent& e);

}  // namespace panoptes::sim
