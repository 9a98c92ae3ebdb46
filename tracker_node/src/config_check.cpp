#include <string>

#include "panoptes/tracker/tracker.hpp"

namespace panoptes::tracker {
namespace {

std::optional<Error> range(const char* field, double value, double lo, double hi) {
  if (value >= lo && value <= hi) return std::nullopt;
  return Error{field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], is " +
                          std::to_string(value)};
}

}  // namespace

std::optional<Error> checkConfig(const config::TrackerConfig& c) {
  if (c.blur_kernel() < 0 || (c.blur_kernel() > 1 && c.blur_kernel() % 2 == 0)) {
    return Error{"blur_kernel", "must be odd (or 0/1 for no blur), is " + std::to_string(c.blur_kernel())};
  }
  const std::optional<Error> checks[] = {
      range("blur_sigma", c.blur_sigma(), 0, 50),
      c.learning_rate() == -1 ? std::nullopt : range("learning_rate", c.learning_rate(), 0, 1),
      range("history", c.history(), 1, 1e6),
      range("var_threshold", c.var_threshold(), 1e-6, 1e6),
      range("warmup_frames", c.warmup_frames(), 0, 1e6),
      range("foreground_threshold", c.foreground_threshold(), 1, 255),
      range("morph_open", c.morph_open(), 0, 101),
      range("morph_close", c.morph_close(), 0, 101),
      range("min_area", c.min_area(), 0, 1e9),
      range("max_area", c.max_area(), c.min_area(), 1e9),
      range("min_aspect", c.min_aspect(), 0, 1e3),
      range("max_aspect", c.max_aspect(), c.min_aspect(), 1e3),
      range("min_fill", c.min_fill(), 0, 1),
      range("match_threshold", c.match_threshold(), 0, 1),
      range("scale_step", c.scale_step(), 1.0001, 4),
      range("scale_levels", c.scale_levels(), 0, 8),
      range("search_sigmas", c.search_sigmas(), 1e-3, 100),
      range("min_search_px", c.min_search_px(), 0, 1e4),
      range("update_threshold", c.update_threshold(), 0, 1),
      range("max_drift", c.max_drift(), 0, 2),
      range("update_blend", c.update_blend(), 1e-6, 1),
      range("hue_bins", c.hue_bins(), 2, 180),
      range("min_saturation", c.min_saturation(), 0, 255),
      range("confirm_hits", c.confirm_hits(), 1, 1e4),
      range("max_coast_s", c.max_coast_s(), 0, 1e4),
      range("min_iou", c.min_iou(), 0, 1),
      range("appearance_weight", c.appearance_weight(), 0, 1),
      range("process_noise", c.process_noise(), 1e-6, 1e6),
      range("measurement_noise", c.measurement_noise(), 1e-6, 1e6),
      range("max_path", c.max_path(), 0, 1e7),
      range("detect_scale", c.detect_scale(), 0.05, 1),
      range("max_template_area", c.max_template_area(), 0, 1e8),
      range("size_noise", c.size_noise(), 0, 1e6),
      range("reacquire_threshold", c.reacquire_threshold(), 0, 1),
      range("scale_margin", c.scale_margin(), 0, 1),
      range("person_aspect", c.person_aspect(), 0, 100),
      range("min_support", c.min_support(), 0, 1),
      range("person_height_m", c.person_height_m(), 0.1, 10),
      range("person_width_m", c.person_width_m(), 0.05, 5),
      range("split_aspect_share", c.split_aspect_share(), 0, 1),
      range("split_person_widths", c.split_person_widths(), 1, 100),
      range("split_slack", c.split_slack(), 0, 1),
      range("fit_trigger_width", c.fit_trigger_width(), 1, 100),
      range("fit_trigger_height", c.fit_trigger_height(), 1, 100),
      range("fit_background_cost", c.fit_background_cost(), 0, 10),
      range("fit_min_gain", c.fit_min_gain(), 0, 1),
      range("fit_min_new", c.fit_min_new(), 0, 1),
      range("track_split_reach", c.track_split_reach(), 0, 2),
      range("fit_max_persons", c.fit_max_persons(), 1, 64),
      range("hidden_feet_share", c.hidden_feet_share(), 0, 1),
      range("min_visible_share", c.min_visible_share(), 0, 1),
      range("anchor_slack_px", c.anchor_slack_px(), 0, 1e4),
      range("min_value", c.min_value(), 0, 255),
      range("min_color_share", c.min_color_share(), 0, 1),
      range("appearance_width_px", c.appearance_width_px(), 2, 1e3),
      range("appearance_height_px", c.appearance_height_px(), 2, 1e3),
      range("duplicate_iou", c.duplicate_iou(), 0, 1),
      range("duplicate_inside", c.duplicate_inside(), 0, 1),
      range("hidden_iou", c.hidden_iou(), 0, 1),
      range("clean_iou", c.clean_iou(), 0, 1),
      range("clean_size_ratio", c.clean_size_ratio(), 1e-6, 1),
      range("detection_weight", c.detection_weight(), 0, 1),
      range("initial_speed_sigma", c.initial_speed_sigma(), 0, 1e6),
      range("birth_margin", c.birth_margin(), 0, 10),
      range("birth_overlap", c.birth_overlap(), 0, 1),
      range("ghost_iou", c.ghost_iou(), 0, 1),
      range("part_area_ratio", c.part_area_ratio(), 1e-6, 1),
      range("duplicate_frames", c.duplicate_frames(), 1, 1e6),
      range("reanchor_frames", c.reanchor_frames(), 1, 1e6),
      range("color_blend", c.color_blend(), 0, 1),
      range("color_learn_hits", c.color_learn_hits(), 1, 1e6),
      range("hold_margin", c.hold_margin(), 0, 10),
      range("look_learn_hits", c.look_learn_hits(), 0, 1e6),
      range("look_window", c.look_window(), 1, 1e6),
      range("tuned_fps", c.tuned_fps(), 0, 1000),
  };
  for (const auto& e : checks) {
    if (e) return e;
  }
  for (int i = 0; i < c.ignore_size(); ++i) {
    if (c.ignore(i).w() <= 0 || c.ignore(i).h() <= 0) {
      return Error{"ignore[" + std::to_string(i) + "]", "width and height must be positive"};
    }
  }
  return std::nullopt;
}

}  // namespace panoptes::tracker
