#pragma once
// The inside of the tracker core, shared by its sources: the state of one
// track (TrackData) and Tracker::Impl, whose stages Tracker::update runs
// once per frame (Impl::step, tracker.cpp). The stages, by source:
//   tracker.cpp      the step, preprocessing, detection, the report
//   search.cpp       each track's template (or colour) searched around its prediction
//   association.cpp  duplicate matches, detections to tracks (Hungarian), each
//                    track's measurement (hidden targets, clean detections)
//   lifecycle.cpp    Kalman prediction and correction, coast or delete, births,
//                    duplicate tracks
//   appearance.cpp   template and colour learning
// Nothing here is part of the core's interface (tracker.hpp).

#include <algorithm>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/video/tracking.hpp>

#include "color_model.hpp"
#include "panoptes/tracker/detection.hpp"
#include "panoptes/tracker/template_match.hpp"
#include "panoptes/tracker/tracker.hpp"

namespace panoptes::tracker {
namespace detail {

struct TrackData {
  Track out;
  cv::KalmanFilter kf{6, 4, 0, CV_64F};
  TrackTemplate templ;
  ColorModel color;
  TemplateSearch searcher;
  TemplateSearch anchor_searcher;
  std::deque<cv::Point2d> path;
  std::int64_t last_measured_ns = 0;
  int template_index = -1;  // MODE_TEMPLATE_ONLY: which given template
  // This frame:
  cv::Rect2d predicted;
  double sigma_x = 0, sigma_y = 0;
  std::optional<Match> match;
  MatchMethod match_method = MatchMethod::kPrediction;
  int detection = -1;          // index of its detection, -1: none
  double detection_score = 0;  // 1 - association cost of that detection
  int overlap_frames = 0;  // consecutive frames on top of an older track
  // The box reported this frame when it differs from the filter's: the
  // clean detection of the target.
  std::optional<cv::Rect2d> detected_box;
  int clean_unmatched = 0;  // consecutive frames held by a clean detection while its template found nothing
  float look_weight = 0;   // accumulated weight of out.look (appearance::blend)
  cv::Mat small_templ;     // the template at appearance_size
  std::uint32_t small_templ_source = ~0u;
};

}  // namespace detail

struct Tracker::Impl {
  using TrackData = detail::TrackData;

  config::TrackerConfig config;
  MatchMethod method;
  SearchSettings settings;
  SearchSettings anchor_settings;  // finer steps, around the running match
  ColorSettings color_settings;
  cv::Size appearance_size;  // appearance_width_px x appearance_height_px
  std::vector<cv::Mat> given_templates;
  std::vector<int> pending_templates;
  std::optional<ForegroundDetector> detector;
  PersonSize person_size;
  std::vector<std::unique_ptr<TrackData>> tracks;
  std::vector<cv::Rect2d> hold;  // this frame: where the background is not learnt
  std::uint64_t next_id = 1;
  std::int64_t frames = 0;
  std::int64_t last_ns = 0;
  cv::Size size;
  cv::Mat gray, blurred, blurred_bgr, small_patch;
  bool have_blurred_bgr = false;
  const cv::Mat* match_image = nullptr;
  const cv::Mat* bgr = nullptr;
  cv::Mat empty;

  bool colorMode() const { return config.mode() == config::MODE_COLOR; }
  bool templateOnly() const { return config.mode() == config::MODE_TEMPLATE_ONLY; }

  // The box of a Kalman state (cx, cy, w, h, vx, vy); at least 4 x 4 px.
  static cv::Rect2d boxOf(const cv::Mat& state) {
    const double cx = state.at<double>(0), cy = state.at<double>(1);
    const double w = std::max(4.0, state.at<double>(2)), h = std::max(4.0, state.at<double>(3));
    return {cx - w / 2, cy - h / 2, w, h};
  }
  // Share of `box` inside an image of `image` size.
  static double visibleShare(const cv::Rect2d& box, cv::Size image) {
    const double area = box.area();
    return area > 0 ? (box & cv::Rect2d(0, 0, image.width, image.height)).area() / area : 0.0;
  }

  // Where a track is this frame: its match, else its prediction.
  cv::Rect2d reference(const TrackData& t) const { return t.match ? t.match->box : t.predicted; }

  // What measures a track this frame: its match, its detection, both
  // (blended when the detection is its alone), or nothing.
  struct Measurement {
    std::optional<cv::Rect2d> box;
    double score = 0;
    MatchMethod method = MatchMethod::kPrediction;
    const Blob* detection = nullptr;  // the track's own detection
    bool clean = false;               // and it is clean (see clean())
  };

  // tracker.cpp: the step; preprocessing, detection, the report
  Tracks step(const cv::Mat& frame, std::int64_t t_ns);
  void preprocess(const cv::Mat& frame);
  const cv::Mat& blurredBgr(const cv::Mat& frame);
  // `interval_s`: the time since the frame before (0: the first).
  std::vector<Blob> detect(const cv::Mat& frame, double interval_s);
  // Blobs holding more tracked people than they were split into, fitted
  // again with a box per person seeded at their predictions.
  void splitByTracks(std::vector<Blob>& detections) const;
  cv::Mat cut(const cv::Mat& image, const cv::Rect2d& box) const;
  void restart(cv::Size new_size);
  Tracks report();
  void forgetDeleted();

  // search.cpp
  void search();
  void searchTrack(TrackData& t);
  cv::Rect searchWindow(const TrackData& t) const;
  void colourSearch(TrackData& t, const cv::Rect& window, double threshold);
  bool supported(const cv::Rect2d& box) const;
  void measureSize(TrackData& t, Match& m);

  // association.cpp
  void resolveDuplicates();
  void associate(const std::vector<Blob>& detections);
  double appearanceSimilarity(TrackData& t, const cv::Mat& patch);
  Measurement measure(TrackData& t, const std::vector<Blob>& detections);
  void dropHiddenMatch(TrackData& t, const Blob* d) const;
  bool clean(const TrackData& t, const Blob& d) const;
  bool onOtherTrack(const TrackData& t, const cv::Rect2d& box, double min_iou, bool with_detection) const;
  // A detection no other track overlaps: it is this target's alone.
  bool alone(const TrackData& t, const Blob& d) const { return !onOtherTrack(t, d.box, config.clean_iou(), false); }

  // lifecycle.cpp
  void predict(double dt);
  void predictTrack(TrackData& t, double dt) const;
  void initKalman(TrackData& t, const cv::Rect2d& box) const;
  void update(const std::vector<Blob>& detections, std::int64_t t_ns);
  void updateTrack(TrackData& t, const std::vector<Blob>& detections, std::int64_t t_ns);
  void coastOrDelete(TrackData& t, std::int64_t t_ns) const;
  void correct(TrackData& t, const Measurement& z, std::int64_t t_ns) const;
  void confirm(TrackData& t) const;
  void spawn(const std::vector<Blob>& detections, std::int64_t t_ns);
  bool covered(const cv::Rect2d& box) const;
  std::unique_ptr<TrackData> newTrack(const cv::Rect2d& box, const cv::Mat& templ, std::int64_t t_ns);
  void acquireTemplates(std::int64_t t_ns);
  void mergeDuplicates();

  // appearance.cpp
  void learnFirstLook(TrackData& t, const cv::Rect2d& box);
  void learnAppearance(TrackData& t, const Measurement& z);
};

}  // namespace panoptes::tracker
