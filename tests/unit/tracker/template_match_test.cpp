#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "panoptes/tracker/template_match.hpp"

namespace panoptes::tracker {
namespace {

const MatchMethod kSix[] = {MatchMethod::kSqdiff, MatchMethod::kSqdiffNormed, MatchMethod::kCcorr,
                            MatchMethod::kCcorrNormed, MatchMethod::kCcoeff, MatchMethod::kCcoeffNormed};

// A textured gray image (values 20..120) with a bright textured patch
// (150..250) pasted at `at`. The background is kept darker than the patch
// because plain CCORR (sum of T*I) is drawn to bright places: with a
// brighter background it finds the wrong place, as it should.
struct Scene {
  cv::Mat image, patch;
  cv::Point at{141, 87};
};

Scene texturedScene(double patch_scale = 1.0, std::uint64_t seed = 11) {
  Scene s;
  cv::RNG rng(seed);
  cv::Mat coarse(31, 41, CV_8U);
  rng.fill(coarse, cv::RNG::UNIFORM, 20, 120);
  cv::resize(coarse, s.image, cv::Size(320, 240), 0, 0, cv::INTER_CUBIC);
  cv::Mat fine(240, 320, CV_8U);
  rng.fill(fine, cv::RNG::UNIFORM, 0, 20);
  s.image += fine;
  cv::Mat patch_coarse(8, 6, CV_8U);
  rng.fill(patch_coarse, cv::RNG::UNIFORM, 150, 250);
  cv::resize(patch_coarse, s.patch, cv::Size(30, 40), 0, 0, cv::INTER_CUBIC);
  cv::Mat pasted = s.patch;
  if (patch_scale != 1.0) {
    cv::resize(patch_coarse, pasted,
               cv::Size(static_cast<int>(std::lround(30 * patch_scale)), static_cast<int>(std::lround(40 * patch_scale))),
               0, 0, cv::INTER_CUBIC);
  }
  pasted.copyTo(s.image(cv::Rect(s.at, pasted.size())));
  cv::Mat noise(240, 320, CV_8U);
  rng.fill(noise, cv::RNG::NORMAL, 0, 2);
  s.image += noise;
  return s;
}

class TrackerEachMethod : public ::testing::TestWithParam<MatchMethod> {};

TEST_P(TrackerEachMethod, FindsKnownPatchAtItsPlace) {
  const Scene s = texturedScene();
  SearchSettings settings;
  settings.method = GetParam();
  settings.scale_levels = 0;
  TemplateSearch search;
  const auto m = search.search(s.image, s.patch, s.patch.size(), cv::Rect(100, 50, 120, 120), settings);
  ASSERT_TRUE(m.has_value());
  // Sub-pixel peak: within half a pixel of the true place.
  EXPECT_NEAR(m->box.x, s.at.x, 0.5) << name(GetParam());
  EXPECT_NEAR(m->box.y, s.at.y, 0.5) << name(GetParam());
  // Noise sigma 2 against a patch contrast of ~30: correlation above 0.95.
  EXPECT_GT(m->score, 0.95) << name(GetParam());
  EXPECT_LE(m->score, 1.0);
}

TEST_P(TrackerEachMethod, FullFrameSearchFindsPatch) {
  const Scene s = texturedScene(1.0, 29);
  SearchSettings settings;
  settings.method = GetParam();
  settings.scale_levels = 0;
  TemplateSearch search;
  const auto m = search.search(s.image, s.patch, s.patch.size(), cv::Rect(0, 0, 320, 240), settings);
  ASSERT_TRUE(m.has_value());
  EXPECT_NEAR(m->box.x, s.at.x, 0.5) << name(GetParam());
  EXPECT_NEAR(m->box.y, s.at.y, 0.5) << name(GetParam());
}

INSTANTIATE_TEST_SUITE_P(TrackerSix, TrackerEachMethod, ::testing::ValuesIn(kSix),
                         [](const ::testing::TestParamInfo<MatchMethod>& p) { return std::string(name(p.param)); });

TEST(TrackerScore, AllMethodsGiveTheCorrelationAtOnePlace) {
  // The same template and window: every method's mapped score must equal
  // TM_CCOEFF_NORMED's value there (matchTemplate works in float: 1e-3).
  const Scene s = texturedScene();
  const cv::Rect places[] = {{s.at, s.patch.size()}, {s.at + cv::Point(3, -2), s.patch.size()},
                             {cv::Point(20, 30), s.patch.size()}};
  for (const cv::Rect& place : places) {
    const cv::Mat window = s.image(place);
    cv::Mat out;
    cv::matchTemplate(window, s.patch, out, cv::TM_CCOEFF_NORMED);
    const double expected = std::max(0.0, static_cast<double>(out.at<float>(0, 0)));
    for (MatchMethod m : kSix) {
      cv::matchTemplate(window, s.patch, out, openCvMethod(m));
      const double score = mapScore(m, out.at<float>(0, 0), patchStats(s.patch), patchStats(window));
      EXPECT_NEAR(score, expected, 1e-3) << name(m) << " at " << place;
    }
  }
}

TEST(TrackerScore, MappingIsMonotoneAndInUnitRange) {
  const Scene s = texturedScene();
  const PatchStats t = patchStats(s.patch);
  const PatchStats w = patchStats(s.image(cv::Rect(s.at + cv::Point(2, 1), s.patch.size())));
  for (MatchMethod m : kSix) {
    cv::Mat out;
    cv::matchTemplate(s.image(cv::Rect(s.at + cv::Point(2, 1), s.patch.size())), s.patch, out, openCvMethod(m));
    const double raw = out.at<float>(0, 0);
    const bool decreasing = m == MatchMethod::kSqdiff || m == MatchMethod::kSqdiffNormed;
    double previous = decreasing ? 2.0 : -1.0;
    int changes = 0;
    // Raw values from 0.9 to 1.1 times the real one: around the match,
    // where the mapping must not be flat (further out it clamps at 0 or 1).
    for (int k = -40; k <= 40; ++k) {
      const double r = raw * (1.0 + k / 400.0);
      const double score = mapScore(m, r, t, w);
      ASSERT_GE(score, 0.0) << name(m);
      ASSERT_LE(score, 1.0) << name(m);
      if (decreasing) {
        ASSERT_LE(score, previous + 1e-12) << name(m) << " k=" << k;
      } else {
        ASSERT_GE(score, previous - 1e-12) << name(m) << " k=" << k;
      }
      if (std::abs(score - previous) > 1e-9 && k > -40) ++changes;
      previous = score;
    }
    EXPECT_GT(changes, 5) << name(m) << ": the mapping must not be constant";
  }
}

TEST(TrackerScore, NegativeCorrelationScoresZero) {
  const Scene s = texturedScene();
  cv::Mat inverted = 255 - s.patch;
  for (MatchMethod m : kSix) {
    cv::Mat out;
    cv::matchTemplate(inverted, s.patch, out, openCvMethod(m));
    // Float rounding in matchTemplate: "zero" is below 1e-3.
    EXPECT_LT(mapScore(m, out.at<float>(0, 0), patchStats(s.patch), patchStats(inverted)), 1e-3) << name(m);
  }
}

TEST(TrackerScore, FlatWindowScoresZero) {
  const Scene s = texturedScene();
  const cv::Mat flat(s.patch.size(), CV_8U, cv::Scalar(100));
  cv::Mat out;
  for (MatchMethod m : kSix) {
    cv::matchTemplate(flat, s.patch, out, openCvMethod(m));
    EXPECT_EQ(mapScore(m, out.at<float>(0, 0), patchStats(s.patch), patchStats(flat)), 0.0) << name(m);
  }
}

TEST(TrackerMultiScale, RecoversPatchScaledBy1_2) {
  const Scene s = texturedScene(1.2);
  SearchSettings settings;
  settings.method = MatchMethod::kCcoeffNormed;
  settings.scale_levels = 1;
  settings.scale_step = 1.2;
  TemplateSearch search;
  const auto m = search.search(s.image, s.patch, s.patch.size(), cv::Rect(100, 50, 140, 140), settings);
  ASSERT_TRUE(m.has_value());
  // The pasted patch is 36 x 48 at (141, 87). Scale within 5 %, box within 2 px.
  EXPECT_NEAR(m->scale, 1.2, 0.06);
  EXPECT_NEAR(m->box.x, 141, 2);
  EXPECT_NEAR(m->box.y, 87, 2);
  EXPECT_NEAR(m->box.width, 36, 2);
  EXPECT_NEAR(m->box.height, 48, 2.5);
  EXPECT_GT(m->score, 0.9);

  // Without the extra levels the size stays and the score is lower.
  settings.scale_levels = 0;
  const auto single = search.search(s.image, s.patch, s.patch.size(), cv::Rect(100, 50, 140, 140), settings);
  ASSERT_TRUE(single.has_value());
  EXPECT_LT(single->score, m->score);
}

TEST(TrackerMultiScale, ShrinkingTargetFoundAtSmallerScale) {
  const Scene s = texturedScene(1 / 1.2, 5);
  SearchSettings settings;
  settings.scale_levels = 2;
  TemplateSearch search;
  const auto m = search.search(s.image, s.patch, s.patch.size(), cv::Rect(100, 50, 140, 140), settings);
  ASSERT_TRUE(m.has_value());
  EXPECT_NEAR(m->scale, 1 / 1.2, 0.05);
}

TEST(TrackerMultiScale, ReducedResolutionStillFindsPatch) {
  // As in the tracker: the template is cut from the blurred image it is
  // searched in (blur_kernel 5, sigma 1.2).
  Scene s = texturedScene();
  cv::GaussianBlur(s.image, s.image, cv::Size(5, 5), 1.2);
  s.patch = s.image(cv::Rect(s.at, s.patch.size())).clone();
  SearchSettings settings;
  settings.scale_levels = 1;
  settings.max_template_area = 300;  // the 30 x 40 template is matched at half size
  settings.scale_margin = 0.02;      // as the tracker's default: rounding at half size favours the smaller level
  TemplateSearch search;
  const auto m = search.search(s.image, s.patch, s.patch.size(), cv::Rect(100, 50, 120, 120), settings);
  ASSERT_TRUE(m.has_value());
  // One pixel at half resolution is two here.
  EXPECT_NEAR(m->box.x, s.at.x, 2);
  EXPECT_NEAR(m->box.y, s.at.y, 2);
  EXPECT_NEAR(m->scale, 1.0, 0.06);
}

TEST(TrackerTemplateUpdate, RefusesDriftedPatchAcceptsCloseOne) {
  const Scene s = texturedScene();
  TrackTemplate templ;
  templ.reset(s.patch);
  templ.anchorHere();
  // The same patch with noise: accepted and blended.
  cv::Mat noisy = s.patch.clone(), noise(s.patch.size(), CV_8U);
  cv::RNG rng(1);
  rng.fill(noise, cv::RNG::NORMAL, 0, 4);
  noisy += noise;
  EXPECT_TRUE(templ.update(noisy, 0.5, 0.5));
  // A patch half background: the box slid off the target by half its width.
  const cv::Mat drifted = s.image(cv::Rect(s.at + cv::Point(15, 0), s.patch.size())).clone();
  ASSERT_LT(normalizedCorrelation(s.patch, drifted), 0.5) << "the drifted patch must really be far";
  const cv::Mat before = templ.current().clone();
  EXPECT_FALSE(templ.update(drifted, 0.5, 0.5));
  EXPECT_EQ(cv::norm(before, templ.current(), cv::NORM_INF), 0.0) << "a refused update leaves the template";
  // With no drift guard to speak of (max_drift 2) it is taken.
  EXPECT_TRUE(templ.update(drifted, 2.0, 1.0));
  EXPECT_EQ(cv::norm(drifted, templ.current(), cv::NORM_INF), 0.0);
}

TEST(TrackerTemplateUpdate, BlendsWithWeight) {
  TrackTemplate templ;
  templ.reset(cv::Mat(8, 8, CV_8U, cv::Scalar(100)));
  EXPECT_TRUE(templ.update(cv::Mat(8, 8, CV_8U, cv::Scalar(200)), 2.0, 0.25));
  EXPECT_EQ(templ.current().at<std::uint8_t>(3, 3), 125);
}

}  // namespace
}  // namespace panoptes::tracker
