// Each track's template (or colour) searched around its prediction.
#include "tracker_impl.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

namespace panoptes::tracker {

// Every track's template (or colour) searched around its prediction.
void Tracker::Impl::search() {
  for (auto& t : tracks) searchTrack(*t);
}

void Tracker::Impl::searchTrack(TrackData& t) {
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

cv::Rect Tracker::Impl::searchWindow(const TrackData& t) const {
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

void Tracker::Impl::colourSearch(TrackData& t, const cv::Rect& window, double threshold) {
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
bool Tracker::Impl::supported(const cv::Rect2d& box) const {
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
void Tracker::Impl::measureSize(TrackData& t, Match& m) {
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

}  // namespace panoptes::tracker
