// A track's life: Kalman prediction and correction, coasting or deletion,
// confirmation, births, and the end of duplicate tracks.
#include "tracker_impl.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "panoptes/common/time.hpp"

namespace panoptes::tracker {
namespace {

// The Kalman measurement (cx, cy, w, h) of a box.
cv::Mat measurementOf(const cv::Rect2d& b) {
  return (cv::Mat_<double>(4, 1) << b.x + b.width / 2, b.y + b.height / 2, b.width, b.height);
}

}  // namespace

// Every track's Kalman prediction to this frame.
void Tracker::Impl::predict(double dt) {
  for (auto& t : tracks) predictTrack(*t, dt);
}

void Tracker::Impl::predictTrack(TrackData& t, double dt) const {
  cv::Mat& f = t.kf.transitionMatrix;
  f.at<double>(0, 4) = dt;
  f.at<double>(1, 5) = dt;
  const double q = config.process_noise() * config.process_noise();
  const double s = config.size_noise() * config.size_noise();
  cv::Mat& n = t.kf.processNoiseCov;
  n = cv::Mat::zeros(6, 6, CV_64F);
  for (int i = 0; i < 2; ++i) {
    n.at<double>(i, i) = q * std::pow(dt, 4) / 4;
    n.at<double>(i, i + 4) = n.at<double>(i + 4, i) = q * std::pow(dt, 3) / 2;
    n.at<double>(i + 4, i + 4) = q * dt * dt;
  }
  n.at<double>(2, 2) = n.at<double>(3, 3) = s * dt;
  t.kf.predict();
  t.predicted = boxOf(t.kf.statePre);
  t.sigma_x = std::sqrt(t.kf.errorCovPre.at<double>(0, 0));
  t.sigma_y = std::sqrt(t.kf.errorCovPre.at<double>(1, 1));
}

void Tracker::Impl::initKalman(TrackData& t, const cv::Rect2d& box) const {
  cv::setIdentity(t.kf.transitionMatrix);
  t.kf.measurementMatrix = cv::Mat::zeros(4, 6, CV_64F);
  for (int i = 0; i < 4; ++i) t.kf.measurementMatrix.at<double>(i, i) = 1;
  const double r = config.measurement_noise() * config.measurement_noise();
  t.kf.measurementNoiseCov = cv::Mat::diag((cv::Mat_<double>(4, 1) << r, r, 4 * r, 4 * r));
  const double v = config.initial_speed_sigma() * config.initial_speed_sigma();
  t.kf.errorCovPost = cv::Mat::diag((cv::Mat_<double>(6, 1) << r, r, 4 * r, 4 * r, v, v));
  const cv::Mat z = measurementOf(box);
  t.kf.statePost = (cv::Mat_<double>(6, 1) << z.at<double>(0), z.at<double>(1), z.at<double>(2),
                    z.at<double>(3), 0, 0);
}

// Measure, coast or delete, learn appearance: one track after the other,
// since a track's dropped match and new state are seen by the checks of
// the tracks after it (onOtherTrack: hidden, clean, alone).
void Tracker::Impl::update(const std::vector<Blob>& detections, std::int64_t t_ns) {
  for (auto& t : tracks) updateTrack(*t, detections, t_ns);
}

void Tracker::Impl::updateTrack(TrackData& t, const std::vector<Blob>& detections, std::int64_t t_ns) {
  const Measurement z = measure(t, detections);
  ++t.out.age;
  if (!z.box) {
    coastOrDelete(t, t_ns);
    return;
  }
  correct(t, z, t_ns);
  if (t.out.state == TrackState::kTentative) {
    learnFirstLook(t, *z.box);
    if (static_cast<int>(t.out.hits) >= config.confirm_hits()) confirm(t);
    return;
  }
  t.out.state = TrackState::kConfirmed;
  learnAppearance(t, z);
}

// No measurement: the track coasts on its prediction, or ends (a
// tentative track, one lost for max_coast_s, one that left the image).
void Tracker::Impl::coastOrDelete(TrackData& t, std::int64_t t_ns) const {
  t.detected_box.reset();
  t.kf.statePost = t.kf.statePre.clone();
  t.kf.errorCovPost = t.kf.errorCovPre.clone();
  t.out.coast_s = toSeconds(t_ns - t.last_measured_ns);
  t.out.method = MatchMethod::kPrediction;
  t.out.score = 0;
  if (t.out.state == TrackState::kTentative || t.out.coast_s > config.max_coast_s() ||
      visibleShare(t.predicted, size) < config.min_visible_share()) {
    t.out.state = TrackState::kDeleted;
  } else {
    t.out.state = TrackState::kCoasting;
  }
}

void Tracker::Impl::correct(TrackData& t, const Measurement& z, std::int64_t t_ns) const {
  t.kf.correct(measurementOf(*z.box));
  // The clean detection of a target (no other track touches it, about
  // the track's size: not a part left visible by an occluder) fits its
  // pixels; the filter's estimate lags behind by its noise model (a box
  // off by IoU 0.2-0.5 is a false positive and a miss at once). The
  // filter still gets the blended measurement, so motion stays smooth.
  if (z.clean) {
    t.detected_box = z.detection->box;
  } else {
    t.detected_box.reset();
  }
  t.last_measured_ns = t_ns;
  t.out.coast_s = 0;
  t.out.score = std::clamp(z.score, 0.0, 1.0);
  t.out.method = z.method;
  ++t.out.hits;
}

void Tracker::Impl::confirm(TrackData& t) const {
  t.out.state = TrackState::kConfirmed;
  t.templ.anchorHere();
}

// New tracks: from detections no track took or covers, or (template
// only) from the given templates not being tracked.
void Tracker::Impl::spawn(const std::vector<Blob>& detections, std::int64_t t_ns) {
  if (templateOnly()) {
    acquireTemplates(t_ns);
    return;
  }
  std::vector<char> taken(detections.size(), 0);
  for (const auto& t : tracks) {
    if (t->detection >= 0) taken[static_cast<std::size_t>(t->detection)] = 1;
  }
  for (std::size_t j = 0; j < detections.size(); ++j) {
    if (taken[j] || covered(detections[j].box)) continue;
    const cv::Rect2d& box = detections[j].box;
    const cv::Mat patch = cut(*match_image, box);
    if (patch.empty()) continue;
    auto t = newTrack(box, patch, t_ns);
    t->out.hits = 1;
    t->out.age = 1;
    t->out.score = 1;
    t->out.method = MatchMethod::kDetection;
    t->out.state = TrackState::kTentative;
    if (config.confirm_hits() <= 1) confirm(*t);
    tracks.push_back(std::move(t));
  }
}

// A live track's box, grown by birth_margin, covers more than
// birth_overlap of `box`.
bool Tracker::Impl::covered(const cv::Rect2d& box) const {
  const double margin = config.birth_margin();
  for (const auto& t : tracks) {
    if (t->out.state == TrackState::kDeleted) continue;
    cv::Rect2d ref = reference(*t);
    ref.x -= ref.width * margin / 2;
    ref.y -= ref.height * margin / 2;
    ref.width *= 1 + margin;
    ref.height *= 1 + margin;
    if ((ref & box).area() > config.birth_overlap() * box.area()) return true;
  }
  return false;
}

std::unique_ptr<detail::TrackData> Tracker::Impl::newTrack(const cv::Rect2d& box, const cv::Mat& templ, std::int64_t t_ns) {
  auto t = std::make_unique<TrackData>();
  t->out.id = next_id++;
  initKalman(*t, box);
  t->templ.reset(templ);
  if (bgr->channels() == 3) t->color.learn(*bgr, box, color_settings, 1.0);
  t->last_measured_ns = t_ns;
  t->predicted = box;
  return t;
}

void Tracker::Impl::acquireTemplates(std::int64_t t_ns) {
  SearchSettings full = settings;
  full.scale_levels = std::max(settings.scale_levels, 2);
  for (auto it = pending_templates.begin(); it != pending_templates.end();) {
    cv::Mat templ = given_templates[static_cast<std::size_t>(*it)];
    if (templ.channels() != match_image->channels()) {
      cv::cvtColor(templ, templ, templ.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_GRAY2BGR);
    }
    TemplateSearch searcher;
    const auto m = searcher.search(*match_image, templ, templ.size(), cv::Rect(0, 0, size.width, size.height), full);
    if (!m || m->score < config.match_threshold()) {
      ++it;
      continue;
    }
    const cv::Mat patch = cut(*match_image, m->box);
    auto t = newTrack(m->box, patch.empty() ? templ : patch, t_ns);
    t->templ.setAnchor(templ);
    t->template_index = *it;
    t->out.state = TrackState::kConfirmed;
    t->out.hits = 1;
    t->out.score = m->score;
    t->out.method = method;
    tracks.push_back(std::move(t));
    it = pending_templates.erase(it);
  }
}

// Two tracks on one target for a while (a second birth from part of a
// blob, or two trackers that ended up on the same person): the younger
// one ends. A short overlap is two people crossing and is left alone.
void Tracker::Impl::mergeDuplicates() {
  for (auto& a : tracks) {
    if (a->out.state == TrackState::kDeleted || a->out.state == TrackState::kTentative) continue;
    bool overlapped = false;
    for (auto& b : tracks) {
      if (a == b || b->out.state == TrackState::kDeleted || b->out.state == TrackState::kTentative) continue;
      const cv::Rect2d ra = boxOf(a->kf.statePost), rb = boxOf(b->kf.statePost);
      const double inside = (ra & rb).area() / std::min(ra.area(), rb.area());
      const double overlap = iou(ra, rb);
      // A track that has no detection of its own while it overlaps one
      // that has is a ghost beside that target (a template that slid
      // onto part of it): it yields even at a looser overlap.
      if (overlap > config.ghost_iou() && a->detection < 0 && b->detection >= 0) {
        overlapped = true;
        continue;
      }
      if (overlap <= config.duplicate_iou() && inside <= config.duplicate_inside()) continue;
      // A box mostly inside a much larger one is a part of that target;
      // otherwise the younger of two alike boxes yields.
      const double ratio = ra.area() / rb.area();
      const double part = config.part_area_ratio();
      const bool a_yields = ratio < part ? true : (ratio > 1 / part ? false : a->out.hits < b->out.hits);
      if (a_yields) overlapped = true;
    }
    a->overlap_frames = overlapped ? a->overlap_frames + 1 : 0;
    if (a->overlap_frames >= config.duplicate_frames()) a->out.state = TrackState::kDeleted;
  }
}

}  // namespace panoptes::tracker
