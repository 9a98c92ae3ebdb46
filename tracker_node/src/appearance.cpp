// Learning a track's look: its template (and anchor), its hue histogram,
// and the upper and lower body colours it reports (appearance.hpp).
#include "tracker_impl.hpp"

namespace panoptes::tracker {

// A tentative track takes its look afresh from each detection.
void Tracker::Impl::learnFirstLook(TrackData& t, const cv::Rect2d& box) {
  t.templ.reset(cut(*match_image, box));
  if (bgr->channels() == 3) t.color.learn(*bgr, box, color_settings, 1.0);
}

// A confirmed track's template follows confident matches and clean
// detections; its hue histogram is blended in every few hits.
void Tracker::Impl::learnAppearance(TrackData& t, const Measurement& z) {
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
  // The reported look: from clean detections only (the target alone in its
  // box, seen as foreground), every look_learn_hits hits.
  if (z.clean && z.detection != nullptr && bgr->channels() == 3 && config.look_learn_hits() > 0 &&
      t.out.hits % static_cast<std::uint32_t>(config.look_learn_hits()) == 0) {
    const appearance::Appearance seen =
        appearance::measure(*bgr, z.detection->box, detector ? detector->mask() : cv::Mat());
    appearance::blend(&t.out.look, &t.look_weight, seen, static_cast<float>(config.look_window()));
  }
  if ((confident || z.clean) && bgr->channels() == 3 && (colorMode() || config.color_fallback()) &&
      t.out.hits % static_cast<std::uint32_t>(config.color_learn_hits()) == 0) {
    t.color.learn(*bgr, *z.box, color_settings, config.color_blend());
  }
}

}  // namespace panoptes::tracker
