#include "panoptes/tracker/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "color_model.hpp"
#include "panoptes/common/assignment.hpp"
#include "panoptes/tracker/detection.hpp"
#include "panoptes/tracker/template_match.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::tracker {

const char* name(MatchMethod method) {
  switch (method) {
    case MatchMethod::kSqdiff: return "SQDIFF";
    case MatchMethod::kSqdiffNormed: return "SQDIFF_NORMED";
    case MatchMethod::kCcorr: return "CCORR";
    case MatchMethod::kCcorrNormed: return "CCORR_NORMED";
    case MatchMethod::kCcoeff: return "CCOEFF";
    case MatchMethod::kCcoeffNormed: return "CCOEFF_NORMED";
    case MatchMethod::kColor: return "COLOR";
    case MatchMethod::kDetection: return "DETECTION";
    case MatchMethod::kPrediction: return "PREDICTION";
  }
  return "?";
}

const char* name(TrackState state) {
  switch (state) {
    case TrackState::kTentative: return "TENTATIVE";
    case TrackState::kConfirmed: return "CONFIRMED";
    case TrackState::kCoasting: return "COASTING";
    case TrackState::kDeleted: return "DELETED";
  }
  return "?";
}

namespace {

// An association cost no pair can have (the gate refused it). The
// tuning thresholds are TrackerConfig's fields (tracker.proto).
constexpr double kForbidden = 1e6;

MatchMethod fromConfig(config::MatchMethodConfig m) { return static_cast<MatchMethod>(static_cast<int>(m)); }

cv::Rect2d boxOf(const cv::Mat& state) {
  const double cx = state.at<double>(0), cy = state.at<double>(1);
  const double w = std::max(4.0, state.at<double>(2)), h = std::max(4.0, state.at<double>(3));
  return {cx - w / 2, cy - h / 2, w, h};
}

cv::Mat measurementOf(const cv::Rect2d& b) {
  return (cv::Mat_<double>(4, 1) << b.x + b.width / 2, b.y + b.height / 2, b.width, b.height);
}

double visibleShare(const cv::Rect2d& box, cv::Size image) {
  const double area = box.area();
  return area > 0 ? (box & cv::Rect2d(0, 0, image.width, image.height)).area() / area : 0.0;
}

cv::Rect2d blend(const cv::Rect2d& a, const cv::Rect2d& b, double wb) {
  const double wa = 1 - wb;
  const double cx = wa * (a.x + a.width / 2) + wb * (b.x + b.width / 2);
  const double cy = wa * (a.y + a.height / 2) + wb * (b.y + b.height / 2);
  const double w = wa * a.width + wb * b.width, h = wa * a.height + wb * b.height;
  return {cx - w / 2, cy - h / 2, w, h};
}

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
  cv::Mat small_templ;     // the template at appearance_size
  std::uint32_t small_templ_source = ~0u;
};

}  // namespace

struct Tracker::Impl {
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

  void initKalman(TrackData& t, const cv::Rect2d& box) const {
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

  void predictTrack(TrackData& t, double dt) const {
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

  cv::Mat cut(const cv::Mat& image, const cv::Rect2d& box) const {
    const cv::Rect r = cv::Rect(cv::Point(static_cast<int>(std::lround(box.x)), static_cast<int>(std::lround(box.y))),
                                cv::Size(static_cast<int>(std::lround(box.width)),
                                         static_cast<int>(std::lround(box.height)))) &
                       cv::Rect(0, 0, image.cols, image.rows);
    if (r.width < 4 || r.height < 4) return {};
    return image(r).clone();
  }

  cv::Rect searchWindow(const TrackData& t) const {
    const cv::Rect2d& p = t.predicted;
    const double cap = 2.0 * std::max(p.width, p.height) + config.min_search_px();
    const double grow = std::pow(config.scale_step(), config.scale_levels()) - 1.0;
    const double mx = std::min(cap, std::max(config.min_search_px(), config.search_sigmas() * t.sigma_x)) +
                      grow * p.width / 2;
    const double my = std::min(cap, std::max(config.min_search_px(), config.search_sigmas() * t.sigma_y)) +
                      grow * p.height / 2;
    return cv::Rect(cv::Point(static_cast<int>(std::floor(p.x - mx)), static_cast<int>(std::floor(p.y - my))),
                    cv::Point(static_cast<int>(std::ceil(p.x + p.width + mx)),
                              static_cast<int>(std::ceil(p.y + p.height + my))));
  }

  void searchTrack(TrackData& t) {
    t.match.reset();
    t.match_method = MatchMethod::kPrediction;
    if (visibleShare(t.predicted, size) < config.min_visible_share()) return;
    const cv::Rect window = searchWindow(t);
    const double threshold =
        t.out.state == TrackState::kCoasting ? config.reacquire_threshold() : config.match_threshold();
    if (colorMode()) {
      colourSearch(t, window, threshold);
      return;
    }
    auto m = t.searcher.search(*match_image, t.templ.current(), t.predicted.size(), window, settings);
    if (m && m->score >= threshold) {
      measureSize(t, *m);
      if (m->box.area() < config.min_area()) return;  // smaller than any object: lost
      if (!supported(m->box)) return;
      t.match = m;
      t.match_method = method;
      return;
    }
    if (config.color_fallback() && t.color.valid() && t.out.state != TrackState::kTentative) {
      colourSearch(t, window, threshold);
    }
  }

  void colourSearch(TrackData& t, const cv::Rect& window, double threshold) {
    const auto m = t.color.search(*bgr, t.predicted, window);
    if (m && m->score >= threshold && supported(m->box)) {
      t.match = m;
      t.match_method = MatchMethod::kColor;
    }
  }

  // A match on a place where nothing moves is the background behind a
  // target that left or is hidden (template trackers lock onto it and
  // score it well): it is not taken. Without a background model (template
  // only) every match counts.
  bool supported(const cv::Rect2d& box) const {
    if (!detector || frames <= config.warmup_frames()) return true;
    const cv::Mat& mask = detector->mask();
    const double k = detector->scale();
    const cv::Rect r = cv::Rect(cv::Rect2d(box.x * k, box.y * k, box.width * k, box.height * k)) &
                       cv::Rect(0, 0, mask.cols, mask.rows);
    if (r.area() <= 0) return false;
    return cv::countNonZero(mask(r)) >= config.min_support() * r.area();
  }

  // The running template follows appearance but cannot tell size: cut
  // again at the box every frame, it absorbs any scale error. The size is
  // measured against the anchor instead, which never changes, so errors do
  // not compound. Without an anchor (or when it does not match) the size
  // stays the prediction's unless the template search found another level.
  void measureSize(TrackData& t, Match& m) {
    const cv::Mat& a = t.templ.anchor();
    const cv::Point2d centre(m.box.x + m.box.width / 2, m.box.y + m.box.height / 2);
    if (a.empty() || !templateOnly()) {
      // With a background model the size comes from clean detections;
      // the template's levels change it only when another level wins.
      if (m.scale == 1.0) m.box = cv::Rect2d(centre.x - t.predicted.width / 2, centre.y - t.predicted.height / 2,
                                             t.predicted.width, t.predicted.height);
      return;
    }
    const double base = t.predicted.height / a.rows;
    const cv::Size2d anchor_size(a.cols * base, a.rows * base);
    const double room = std::pow(anchor_settings.scale_step, anchor_settings.scale_levels);
    const double hw = anchor_size.width * room / 2 + config.anchor_slack_px(),
                 hh = anchor_size.height * room / 2 + config.anchor_slack_px();
    const cv::Rect window(cv::Point(static_cast<int>(std::floor(centre.x - hw)), static_cast<int>(std::floor(centre.y - hh))),
                          cv::Point(static_cast<int>(std::ceil(centre.x + hw)), static_cast<int>(std::ceil(centre.y + hh))));
    const auto am = t.anchor_searcher.search(*match_image, a, anchor_size, window, anchor_settings);
    cv::Size2d found = m.scale == 1.0 ? t.predicted.size() : m.box.size();
    cv::Point2d at = centre;
    if (am && am->score >= config.match_threshold()) found = am->box.size();
    // A confident anchor match also gives the place: the running template
    // may have slid a little along its updates.
    if (am && am->score >= config.update_threshold()) at = {am->box.x + am->box.width / 2, am->box.y + am->box.height / 2};
    m.box = cv::Rect2d(at.x - found.width / 2, at.y - found.height / 2, found.width, found.height);
  }

  // Two tracks matched onto one place: the weaker keeps its prediction.
  void resolveDuplicates() {
    for (auto& a : tracks) {
      for (auto& b : tracks) {
        if (a == b || !a->match || !b->match) continue;
        const cv::Rect2d& ra = a->match->box;
        const cv::Rect2d& rb = b->match->box;
        const double inside = (ra & rb).area() / std::min(ra.area(), rb.area());
        if (iou(ra, rb) <= config.duplicate_iou() && inside <= config.duplicate_inside()) continue;
        TrackData& weaker = a->out.hits < b->out.hits ? *a : (b->out.hits < a->out.hits ? *b : (a->match->score < b->match->score ? *a : *b));
        weaker.match.reset();
        weaker.match_method = MatchMethod::kPrediction;
      }
    }
  }

  // Two tracks on one target for a while (a second birth from part of a
  // blob, or two trackers that ended up on the same person): the younger
  // one ends. A short overlap is two people crossing and is left alone.
  void mergeDuplicates() {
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

  cv::Rect2d reference(const TrackData& t) const { return t.match ? t.match->box : t.predicted; }

  void associate(const std::vector<Blob>& detections) {
    const int nt = static_cast<int>(tracks.size()), nd = static_cast<int>(detections.size());
    std::vector<double> cost(static_cast<std::size_t>(nt) * nd, kForbidden);
    const double w = config.appearance_weight();
    for (int i = 0; i < nt; ++i) {
      TrackData& t = *tracks[i];
      t.detection = -1;
      const cv::Rect2d ref = reference(t);
      for (int j = 0; j < nd; ++j) {
        const double overlap = iou(ref, detections[j].box);
        if (overlap < config.min_iou()) continue;
        double appearance = 1.0;
        if (w > 0 && !t.templ.empty()) {
          const cv::Mat patch = cut(*match_image, detections[j].box);
          appearance = patch.empty() ? 0.0 : std::max(0.0, appearanceSimilarity(t, patch));
        }
        cost[static_cast<std::size_t>(i) * nd + j] = (1 - w) * (1 - overlap) + w * (1 - appearance);
      }
    }
    const auto assigned = solveAssignment(cost, nt, nd);
    for (int i = 0; i < nt; ++i) {
      if (assigned[i] >= 0 && cost[static_cast<std::size_t>(i) * nd + assigned[i]] < kForbidden / 2) {
        tracks[i]->detection = assigned[i];
        tracks[i]->detection_score = 1 - cost[static_cast<std::size_t>(i) * nd + assigned[i]];
      }
    }
  }

  // NCC of the track's template and a detection's patch, both shrunk to
  // a small fixed size (appearance for association, not localisation).
  double appearanceSimilarity(TrackData& t, const cv::Mat& patch) {
    if (t.small_templ.empty() || t.small_templ_source != t.out.age) {
      cv::resize(t.templ.current(), t.small_templ, appearance_size, 0, 0, cv::INTER_AREA);
      t.small_templ_source = t.out.age;
    }
    cv::resize(patch, small_patch, appearance_size, 0, 0, cv::INTER_AREA);
    return normalizedCorrelation(t.small_templ, small_patch);
  }

  // A detection that overlaps no other track and has about the track's
  // size (not a merge, not a part left visible by an occluder): its box can
  // correct the track's.
  bool clean(const TrackData& t, const Blob& d) const {
    const cv::Rect2d ref = reference(t);
    const double rw = d.box.width / ref.width, rh = d.box.height / ref.height;
    const double k = config.clean_size_ratio();
    if (rw < k || rw > 1 / k || rh < k || rh > 1 / k) return false;
    return alone(t, d);
  }

  // `box` overlaps (IoU > min_iou) another track that is not tentative
  // (and, with `with_detection`, has a detection this frame).
  bool onOtherTrack(const TrackData& t, const cv::Rect2d& box, double min_iou, bool with_detection) const {
    for (const auto& o : tracks) {
      if (o.get() == &t || o->out.state == TrackState::kTentative || (with_detection && o->detection < 0)) continue;
      if (iou(reference(*o), box) > min_iou) return true;
    }
    return false;
  }

  // A detection no other track overlaps: it is this target's alone.
  bool alone(const TrackData& t, const Blob& d) const { return !onOtherTrack(t, d.box, config.clean_iou(), false); }

  std::unique_ptr<TrackData> newTrack(const cv::Rect2d& box, const cv::Mat& templ, std::int64_t t_ns) {
    auto t = std::make_unique<TrackData>();
    t->out.id = next_id++;
    initKalman(*t, box);
    t->templ.reset(templ);
    if (bgr->channels() == 3) t->color.learn(*bgr, box, color_settings, 1.0);
    t->last_measured_ns = t_ns;
    t->predicted = box;
    return t;
  }

  void acquireTemplates(std::int64_t t_ns) {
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

  void preprocess(const cv::Mat& frame) {
    if (frame.channels() == 3) {
      cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    } else {
      gray = frame;
    }
    bgr = &frame;
    const int k = config.blur_kernel();
    if (k > 1) {
      cv::GaussianBlur(gray, blurred, cv::Size(k, k), config.blur_sigma());
    } else {
      blurred = gray;
    }
    match_image = &blurred;
    have_blurred_bgr = false;
    if (config.match_in_color() && frame.channels() == 3) match_image = &blurredBgr(frame);
  }

  const cv::Mat& blurredBgr(const cv::Mat& frame) {
    if (have_blurred_bgr) return blurred_bgr;
    const int k = config.blur_kernel();
    if (k > 1) {
      cv::GaussianBlur(frame, blurred_bgr, cv::Size(k, k), config.blur_sigma());
    } else {
      blurred_bgr = frame;
    }
    have_blurred_bgr = true;
    return blurred_bgr;
  }

  void restart(cv::Size new_size) {
    tracks.clear();
    size = new_size;
    if (!templateOnly()) detector.emplace(config, person_size);
    pending_templates.clear();
    for (int i = 0; i < static_cast<int>(given_templates.size()); ++i) pending_templates.push_back(i);
  }

  // One frame: the stages in order. Each reads what the ones before it left
  // in the tracks (this frame's fields of TrackData).
  Tracks step(const cv::Mat& frame, std::int64_t t_ns) {
    if (frame.empty() || (frame.type() != CV_8UC3 && frame.type() != CV_8UC1)) return {};
    if (frame.size() != size) restart(frame.size());
    const double dt = frames == 0 ? 0.0 : std::max(0.0, toSeconds(t_ns - last_ns));
    last_ns = t_ns;
    ++frames;
    preprocess(frame);
    const std::vector<Blob> detections = detect(frame);
    predict(dt);
    search();
    resolveDuplicates();
    associate(detections);
    update(detections, t_ns);
    spawn(detections, t_ns);
    mergeDuplicates();
    Tracks out = report();
    forgetDeleted();
    return out;
  }

  std::vector<Blob> detect(const cv::Mat& frame) {
    if (!detector) return {};
    return detector->detect(config.detect_in_color() && frame.channels() == 3 ? frame : gray);
  }

  // Every track's Kalman prediction to this frame.
  void predict(double dt) {
    for (auto& t : tracks) predictTrack(*t, dt);
  }

  // Every track's template (or colour) searched around its prediction.
  void search() {
    for (auto& t : tracks) searchTrack(*t);
  }

  // Measure, coast or delete, learn appearance: one track after the other,
  // since a track's dropped match and new state are seen by the checks of
  // the tracks after it (onOtherTrack: hidden, clean, alone).
  void update(const std::vector<Blob>& detections, std::int64_t t_ns) {
    for (auto& t : tracks) updateTrack(*t, detections, t_ns);
  }

  void updateTrack(TrackData& t, const std::vector<Blob>& detections, std::int64_t t_ns) {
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

  // What measures a track this frame: its match, its detection, both
  // (blended when the detection is its alone), or nothing.
  struct Measurement {
    std::optional<cv::Rect2d> box;
    double score = 0;
    MatchMethod method = MatchMethod::kPrediction;
    const Blob* detection = nullptr;  // the track's own detection
    bool clean = false;               // and it is clean (see clean())
  };

  Measurement measure(TrackData& t, const std::vector<Blob>& detections) {
    Measurement z;
    const Blob* d = t.detection >= 0 ? &detections[static_cast<std::size_t>(t.detection)] : nullptr;
    z.detection = d;
    dropHiddenMatch(t, d);
    z.clean = d && clean(t, *d);
    const bool d_alone = d && (z.clean || alone(t, *d));
    if (t.out.state == TrackState::kTentative) {
      // A tentative track lives on detections only, so that a patch of
      // background cannot confirm itself by matching its own template.
      if (d) {
        z.box = d->box;
        z.method = MatchMethod::kDetection;
        z.score = t.detection_score;
      }
    } else if (t.match && d) {
      z.box = d_alone ? blend(t.match->box, d->box, config.detection_weight()) : t.match->box;
      z.method = t.match_method;
      z.score = t.match->score;
    } else if (t.match) {
      z.box = t.match->box;
      z.method = t.match_method;
      z.score = t.match->score;
    } else if (d) {
      z.box = d->box;
      z.method = MatchMethod::kDetection;
      z.score = t.detection_score;
    }
    return z;
  }

  // A match without a detection of its own that lies on a track with one
  // is the template of a hidden target finding its occluder (or a ghost
  // beside a target): not evidence. The track coasts on its prediction,
  // neither reported nor a measurement for fusion, until its target shows
  // again or max_coast_s ends it. Taken as a match, it made a second box on
  // one person (a false 3-D target) and, at a crossing, carried the
  // identity onto the wrong person.
  void dropHiddenMatch(TrackData& t, const Blob* d) const {
    if (!d && t.match && t.out.state != TrackState::kTentative && onOtherTrack(t, t.match->box, config.hidden_iou(), true)) {
      t.match.reset();
      t.match_method = MatchMethod::kPrediction;
    }
  }

  // No measurement: the track coasts on its prediction, or ends (a
  // tentative track, one lost for max_coast_s, one that left the image).
  void coastOrDelete(TrackData& t, std::int64_t t_ns) const {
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

  void correct(TrackData& t, const Measurement& z, std::int64_t t_ns) const {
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

  void confirm(TrackData& t) const {
    t.out.state = TrackState::kConfirmed;
    t.templ.anchorHere();
  }

  // A tentative track takes its look afresh from each detection.
  void learnFirstLook(TrackData& t, const cv::Rect2d& box) {
    t.templ.reset(cut(*match_image, box));
    if (bgr->channels() == 3) t.color.learn(*bgr, box, color_settings, 1.0);
  }

  // A confirmed track's template follows confident matches and clean
  // detections; its hue histogram is blended in every few hits.
  void learnAppearance(TrackData& t, const Measurement& z) {
    const bool confident = t.match && t.match->score >= config.update_threshold();
    if (confident || (!t.match && z.clean)) {
      t.templ.update(cut(*match_image, *z.box), config.max_drift(), config.update_blend());
    }
    // A target held by clean detections while its template finds nothing
    // for a few frames looks otherwise now (it turned, it stood still in
    // another light) and the drift guard refuses every update: template
    // and anchor start again from the detection. Left stale, the track
    // lives on detections alone and loses its target at the next
    // crossing, where the detection is shared.
    t.clean_unmatched = !t.match && z.clean ? t.clean_unmatched + 1 : 0;
    if (t.clean_unmatched >= config.reanchor_frames()) {
      const cv::Mat patch = cut(*match_image, z.detection->box);
      if (!patch.empty()) {
        t.templ.reset(patch);
        t.templ.anchorHere();
      }
      t.clean_unmatched = 0;
    }
    if ((confident || z.clean) && bgr->channels() == 3 && (colorMode() || config.color_fallback()) &&
        t.out.hits % static_cast<std::uint32_t>(config.color_learn_hits()) == 0) {
      t.color.learn(*bgr, *z.box, color_settings, config.color_blend());
    }
  }

  // New tracks: from detections no track took or covers, or (template
  // only) from the given templates not being tracked.
  void spawn(const std::vector<Blob>& detections, std::int64_t t_ns) {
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
  bool covered(const cv::Rect2d& box) const {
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

  // Every track as reported this frame: a clean detection's box if it had
  // one, else the filter's (the prediction's once deleted).
  Tracks report() {
    Tracks out;
    out.reserve(tracks.size());
    for (auto& t : tracks) {
      cv::Rect2d box = boxOf(t->kf.statePost);
      if (t->out.state == TrackState::kDeleted) box = t->predicted;
      else if (t->detected_box) box = *t->detected_box;
      t->out.box = box;
      t->out.foot = footPoint(box);
      t->out.velocity = {t->kf.statePost.at<double>(4), t->kf.statePost.at<double>(5)};
      if (t->out.state != TrackState::kDeleted && config.max_path() > 0) {
        t->path.push_back(t->out.foot);
        while (static_cast<int>(t->path.size()) > config.max_path()) t->path.pop_front();
      }
      t->out.path.assign(t->path.begin(), t->path.end());
      out.push_back(t->out);
    }
    return out;
  }

  // Ended tracks go; a given template whose track ended is searched for
  // again.
  void forgetDeleted() {
    for (const auto& t : tracks) {
      if (t->out.state == TrackState::kDeleted && t->template_index >= 0) {
        pending_templates.push_back(t->template_index);
      }
    }
    tracks.erase(std::remove_if(tracks.begin(), tracks.end(),
                                [](const auto& t) { return t->out.state == TrackState::kDeleted; }),
                 tracks.end());
  }
};


Expected<Tracker> Tracker::create(const config::TrackerConfig& config, std::vector<cv::Mat> templates,
                                PersonSize person_size) {
  if (auto e = checkConfig(config)) return *e;
  if (config.mode() == config::MODE_TEMPLATE_ONLY) {
    if (templates.empty()) return Error{"template_images", "MODE_TEMPLATE_ONLY needs at least one template"};
    for (std::size_t i = 0; i < templates.size(); ++i) {
      const auto& t = templates[i];
      if (t.empty() || (t.type() != CV_8UC3 && t.type() != CV_8UC1) || t.cols < 4 || t.rows < 4) {
        return Error{"template_images[" + std::to_string(i) + "]", "must be an 8-bit gray or BGR image of at least 4x4"};
      }
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->person_size = std::move(person_size);
  impl->method = fromConfig(config.method());
  impl->settings.method = impl->method;
  impl->settings.scale_levels = config.scale_levels();
  impl->settings.scale_step = config.scale_step();
  impl->settings.max_template_area = config.max_template_area();
  impl->settings.scale_margin = config.scale_margin();
  impl->anchor_settings = impl->settings;
  impl->anchor_settings.scale_levels = 1;
  impl->anchor_settings.scale_step = std::sqrt(config.scale_step());
  impl->anchor_settings.scale_margin = config.scale_margin();
  impl->color_settings = ColorSettings::from(config);
  impl->appearance_size = cv::Size(config.appearance_width_px(), config.appearance_height_px());
  if (config.mode() == config::MODE_TEMPLATE_ONLY) impl->given_templates = std::move(templates);
  return Tracker(std::move(impl));
}

Tracker::Tracker(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;
Tracker::~Tracker() = default;

Tracks Tracker::update(const cv::Mat& frame, std::int64_t capture_time_ns) { return impl_->step(frame, capture_time_ns); }

const cv::Mat& Tracker::foreground() const { return impl_->detector ? impl_->detector->mask() : impl_->empty; }

std::int64_t Tracker::frames() const { return impl_->frames; }

}  // namespace panoptes::tracker
