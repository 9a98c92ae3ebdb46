// Which detection and which match measure each track: duplicate matches,
// the Hungarian association of detections to tracks, hidden targets and
// clean detections.
#include "tracker_impl.hpp"

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "panoptes/common/assignment.hpp"

namespace panoptes::tracker {
namespace {

// An association cost no pair can have (the gate refused it).
constexpr double kForbidden = 1e6;

// The box between a and b, b weighing wb (centre and size).
cv::Rect2d blend(const cv::Rect2d& a, const cv::Rect2d& b, double wb) {
  const double wa = 1 - wb;
  const double cx = wa * (a.x + a.width / 2) + wb * (b.x + b.width / 2);
  const double cy = wa * (a.y + a.height / 2) + wb * (b.y + b.height / 2);
  const double w = wa * a.width + wb * b.width, h = wa * a.height + wb * b.height;
  return {cx - w / 2, cy - h / 2, w, h};
}

}  // namespace

// Two tracks matched onto one place: the weaker keeps its prediction.
void Tracker::Impl::resolveDuplicates() {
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

void Tracker::Impl::associate(const std::vector<Blob>& detections) {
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
double Tracker::Impl::appearanceSimilarity(TrackData& t, const cv::Mat& patch) {
  if (t.small_templ.empty() || t.small_templ_source != t.out.age) {
    cv::resize(t.templ.current(), t.small_templ, appearance_size, 0, 0, cv::INTER_AREA);
    t.small_templ_source = t.out.age;
  }
  cv::resize(patch, small_patch, appearance_size, 0, 0, cv::INTER_AREA);
  return normalizedCorrelation(t.small_templ, small_patch);
}

Tracker::Impl::Measurement Tracker::Impl::measure(TrackData& t, const std::vector<Blob>& detections) {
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
void Tracker::Impl::dropHiddenMatch(TrackData& t, const Blob* d) const {
  if (!d && t.match && t.out.state != TrackState::kTentative && onOtherTrack(t, t.match->box, config.hidden_iou(), true)) {
    t.match.reset();
    t.match_method = MatchMethod::kPrediction;
  }
}

// A detection that overlaps no other track and has about the track's
// size (not a merge, not a part left visible by an occluder): its box can
// correct the track's.
bool Tracker::Impl::clean(const TrackData& t, const Blob& d) const {
  const cv::Rect2d ref = reference(t);
  const double rw = d.box.width / ref.width, rh = d.box.height / ref.height;
  const double k = config.clean_size_ratio();
  if (rw < k || rw > 1 / k || rh < k || rh > 1 / k) return false;
  return alone(t, d);
}

// `box` overlaps (IoU > min_iou) another track that is not tentative
// (and, with `with_detection`, has a detection this frame).
bool Tracker::Impl::onOtherTrack(const TrackData& t, const cv::Rect2d& box, double min_iou, bool with_detection) const {
  for (const auto& o : tracks) {
    if (o.get() == &t || o->out.state == TrackState::kTentative || (with_detection && o->detection < 0)) continue;
    if (iou(reference(*o), box) > min_iou) return true;
  }
  return false;
}

}  // namespace panoptes::tracker
