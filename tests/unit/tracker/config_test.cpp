#include <gtest/gtest.h>

#include "panoptes/tracker/tracker.hpp"

namespace panoptes::tracker {
namespace {

TEST(TrackerConfigCheck, DefaultsAreValid) {
  EXPECT_FALSE(checkConfig(config::TrackerConfig()).has_value());
  EXPECT_TRUE(Tracker::create(config::TrackerConfig()).ok());
}

TEST(TrackerConfigCheck, RefusesBadSettingsNamingTheField) {
  struct Case {
    const char* field;
    void (*set)(config::TrackerConfig&);
  };
  const Case cases[] = {
      {"blur_kernel", [](config::TrackerConfig& c) { c.set_blur_kernel(4); }},
      {"match_threshold", [](config::TrackerConfig& c) { c.set_match_threshold(1.5); }},
      {"update_threshold", [](config::TrackerConfig& c) { c.set_update_threshold(-0.1); }},
      {"scale_step", [](config::TrackerConfig& c) { c.set_scale_step(1.0); }},
      {"max_area", [](config::TrackerConfig& c) { c.set_max_area(10); }},
      {"min_fill", [](config::TrackerConfig& c) { c.set_min_fill(2); }},
      {"foreground_threshold", [](config::TrackerConfig& c) { c.set_foreground_threshold(0); }},
      {"learning_rate", [](config::TrackerConfig& c) { c.set_learning_rate(2); }},
      {"confirm_hits", [](config::TrackerConfig& c) { c.set_confirm_hits(0); }},
      {"update_blend", [](config::TrackerConfig& c) { c.set_update_blend(0); }},
      {"detect_scale", [](config::TrackerConfig& c) { c.set_detect_scale(0); }},
      {"ignore[0]", [](config::TrackerConfig& c) { c.add_ignore()->set_w(0); }},
      // Thresholds of the stages (a zero period or ratio would divide by zero).
      {"min_visible_share", [](config::TrackerConfig& c) { c.set_min_visible_share(1.5); }},
      {"appearance_width_px", [](config::TrackerConfig& c) { c.set_appearance_width_px(0); }},
      {"clean_size_ratio", [](config::TrackerConfig& c) { c.set_clean_size_ratio(0); }},
      {"part_area_ratio", [](config::TrackerConfig& c) { c.set_part_area_ratio(0); }},
      {"duplicate_frames", [](config::TrackerConfig& c) { c.set_duplicate_frames(0); }},
      {"reanchor_frames", [](config::TrackerConfig& c) { c.set_reanchor_frames(0); }},
      {"color_learn_hits", [](config::TrackerConfig& c) { c.set_color_learn_hits(0); }},
      {"detection_weight", [](config::TrackerConfig& c) { c.set_detection_weight(-0.1); }},
      {"min_value", [](config::TrackerConfig& c) { c.set_min_value(256); }},
      {"split_person_widths", [](config::TrackerConfig& c) { c.set_split_person_widths(0.5); }},
  };
  for (const auto& k : cases) {
    config::TrackerConfig c;
    k.set(c);
    auto created = Tracker::create(c);
    ASSERT_FALSE(created.ok()) << k.field;
    EXPECT_EQ(created.error().field, k.field);
  }
}

TEST(TrackerConfigCheck, TemplateOnlyNeedsTemplates) {
  config::TrackerConfig c;
  c.set_mode(config::MODE_TEMPLATE_ONLY);
  auto created = Tracker::create(c);
  ASSERT_FALSE(created.ok());
  EXPECT_EQ(created.error().field, "template_images");
}

}  // namespace
}  // namespace panoptes::tracker
