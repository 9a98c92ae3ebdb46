#pragma once
// panoptes_report: what the demo leaves behind after a run (deploy/run-local.sh).
//
//   record  listens on the bus during the run and writes timing.jsonl: the
//           capture, send and receive time of every Targets3D and Alarm, and
//           every NodeStatus (CPU, drops, rates), one JSON object per line.
//   write   after the run, from the run folder: mosaic.avi (the trackers'
//           annotated videos side by side), map.avi (top-down: zones,
//           tripwires, cameras, 3-D tracks, alarms, ground truth), and
//           summary.txt / summary.json (targets, alarms against the
//           scenario's expected events, 3-D accuracy, latency, CPU, drops).
//
// The run folder holds what the demo writes: record.jsonl (`panoptes
// monitor --record`: every Targets3D and Alarm), timing.jsonl (`record`),
// <camera>.rec (tracker_node --record: the camera's frames as JPEG with
// their tracks) or <camera>.annotated.avi (tracker_node --annotate).

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/alarm.pb.h"
#include "panoptes/common/config.hpp"
#include "panoptes/common/recording.hpp"
#include "panoptes/common/track_overlay.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"

namespace panoptes::report {

// One received sample's times, ns on the wall clock.
struct Timing {
  std::int64_t stamp_ns = 0;    // capture time the sample derives from
  std::int64_t sent_ns = 0;     // publisher's send time
  std::int64_t receive_ns = 0;  // the recorder's receive time
};

struct AlarmTiming : Timing {
  msg::AlarmState state = msg::ALARM_STATE_UNSPECIFIED;
  std::string rule_id;
};

struct StatusSample {
  std::int64_t receive_ns = 0;
  msg::NodeStatus status;
};

// Everything a run left, read back. Lines that do not parse (a file cut
// short by a kill) are counted and named in `notes`, never fatal.
struct Run {
  std::filesystem::path dir;
  config::LoadedSite site;
  std::vector<std::string> cameras;  // enabled camera ids, in site order
  std::vector<msg::Targets3D> steps;  // record.jsonl, in order
  std::vector<msg::Alarm> alarms;     // record.jsonl, in order
  std::vector<Timing> step_timing;    // timing.jsonl
  std::vector<AlarmTiming> alarm_timing;
  std::vector<StatusSample> statuses;
  bool have_record = false;
  bool have_timing = false;
  // Ground truth, when every camera renders one synthetic scenario from a
  // known start time.
  std::optional<sim::World> world;
  std::int64_t start_ns = 0;  // capture time of scenario frame 0
  std::vector<std::string> notes;  // what is missing or odd, for the summary
};

// Reads the run folder and the site. Throws only when the site cannot be
// loaded (nothing can be drawn without it).
Run loadRun(const std::filesystem::path& run_dir, const std::filesystem::path& site_file);

struct VideoInfo {
  std::string path;
  int frames = 0;
  int width = 0;
  int height = 0;
  double fps = 0;
};

std::filesystem::path recordingPath(const Run& run, const std::string& camera);  // <dir>/<camera>.rec
std::filesystem::path annotatedPath(const Run& run, const std::string& camera);  // <dir>/<camera>.annotated.avi

// One camera's annotated frames, in order: drawn from its recording when
// there is one (and `prefer_recording`), else read from its live-annotated
// video. A damaged recording gives its whole frames and says what was wrong
// in problems().
class AnnotatedFrames {
 public:
  AnnotatedFrames(const Run& run, const std::string& camera, bool prefer_recording);
  bool open() const { return open_; }
  const std::string& why() const { return why_; }  // why not open
  const std::string& path() const { return path_; }
  cv::Size size() const { return size_; }
  double fps() const { return fps_; }  // 0: unknown
  bool next(cv::Mat& bgr);             // false at the end
  std::string problems() const;

 private:
  bool readRecorded(cv::Mat& out);
  std::string camera_, path_, why_;
  bool open_ = false;
  cv::Size size_;
  double fps_ = 0;
  std::unique_ptr<RecordingReader> reader_;
  TrackOverlay overlay_;
  cv::Mat pending_;  // the first frame, read to learn the size
  std::uint64_t undecodable_ = 0;
  cv::VideoCapture capture_;
};

// `camera`'s annotated video drawn from its recording into `out`; nullopt
// (with a note) when there is no readable recording.
std::optional<VideoInfo> writeAnnotated(Run& run, const std::string& camera, const std::filesystem::path& out);

// Every camera's annotated frames (AnnotatedFrames) in a grid (2x2 for
// four), one output frame per input frame index; a camera whose recording
// or video is missing, unreadable or shorter shows a labelled tile, and a
// note says so. With `per_camera`, each camera's annotated video is written
// too (annotatedPath), from the same pass. nullopt (with a note) when no
// camera could be read at all.
std::optional<VideoInfo> writeMosaic(Run& run, const std::filesystem::path& out, bool per_camera = false);

// Top-down map of the site, one frame per camera frame period from the
// first to the last fusion step. nullopt (with a note) without steps.
std::optional<VideoInfo> writeMap(Run& run, const std::filesystem::path& out);

// Writes summary.txt and summary.json into the run folder; returns the text.
std::string writeSummary(Run& run, const std::optional<VideoInfo>& mosaic, const std::optional<VideoInfo>& map);

// A writer for the mosaic and map videos: MPEG-4 part 2 (FFmpeg's mpeg4,
// fourcc XVID) in AVI, a tenth of MJPG's size at these sizes; MJPG when that
// encoder is missing. Not open on failure.
cv::VideoWriter openVideo(const std::filesystem::path& out, double fps, cv::Size size);

// `v` with `decimals` digits, right-aligned in `width`, with a sign if asked.
std::string fixed(double v, int decimals, int width = 0, bool sign = false);

// Colour of a global target id (BGR), the same in every output.
cv::Scalar idColour(std::uint64_t id);

}  // namespace panoptes::report
