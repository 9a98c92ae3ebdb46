// bench_tracker_speed: the tracker's per-frame cost, one core
// (cv::setNumThreads(1)), on a 640x480 synthetic scene with 8 walkers.
//  1. The whole pipeline (Tracker::update: blur, background model,
//     blobs, template search, association, Kalman) in frames/s, beside two
//     baselines measured in the same run: a bare MOG2 apply on the full
//     BGR frame and a cvtColor + GaussianBlur of the frame. Target >= 200.
//  2. The windowed multi-scale search (TemplateSearch, 3 scales, window
//     from the tracker's default margins) against cv::matchTemplate over
//     the full frame at the same 3 scales, for the same 8 templates. Target
//     ratio >= 20.
//
//   bench_tracker_speed [--frames N] [--repeat R] [--max-template-area A] [--config 'TrackerConfig fields']

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <vector>

#include <google/protobuf/text_format.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include "panoptes/tracker/template_match.hpp"
#include "panoptes/tracker/tracker.hpp"
#include "synthetic_scene.hpp"

namespace {

namespace tr = panoptes::tracker;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

constexpr std::int64_t kFrameNs = 66'666'667;  // 15 frames/s
constexpr int kEnter = 12;                      // walkers appear after the warm-up

tr::testing::SyntheticScene scene() {
  tr::testing::SyntheticScene s({640, 480}, 5, 3.0);
  const cv::Scalar colours[] = {{40, 40, 210}, {200, 160, 30}, {60, 190, 60},  {170, 60, 170},
                                {30, 140, 220}, {220, 220, 60}, {120, 70, 40}, {90, 90, 240}};
  for (int i = 0; i < 8; ++i) {
    const double x = 60 + (i % 4) * 150, y = 60 + (i / 4) * 220;
    const double vx = (i % 2 ? -1.0 : 1.0) * (0.8 + 0.1 * i), vy = (i / 4 ? -0.4 : 0.4);
    s.add({{x, y}, {vx, vy}, {28.0 + 2 * (i % 3), 70.0 + 4 * (i % 3)}, colours[i], 1.0, kEnter});
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 150;
  int repeat = 3;
  double max_template_area = -1;  // -1: the schema's default
  panoptes::config::TrackerConfig base;  // --config: fields over the defaults
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--frames" && i + 1 < argc) {
      frames = std::max(kEnter + 10, std::atoi(argv[++i]));
    } else if (a == "--max-template-area" && i + 1 < argc) {
      max_template_area = std::atof(argv[++i]);
    } else if (a == "--config" && i + 1 < argc) {
      if (!google::protobuf::TextFormat::MergeFromString(argv[++i], &base)) {
        std::fprintf(stderr, "--config: not TrackerConfig fields in text format: %s\n", argv[i]);
        return 2;
      }
    } else if (a == "--repeat" && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: bench_tracker_speed [--frames N] [--repeat R] [--max-template-area A] [--config TEXT]\n");
      return 2;
    }
  }
  cv::setNumThreads(1);
  const auto s = scene();
  std::vector<cv::Mat> video(static_cast<std::size_t>(frames));
  std::vector<std::vector<tr::testing::TruthBox>> truth(video.size());
  for (int f = 0; f < frames; ++f) s.render(f, video[f], &truth[f]);

  // 1. Pipeline, best of `repeat` runs (the machine is shared).
  double best_pipeline = 1e30;
  std::size_t confirmed = 0;
  for (int r = 0; r < repeat; ++r) {
    panoptes::config::TrackerConfig config = base;
    if (max_template_area >= 0) config.set_max_template_area(max_template_area);
    auto tracker = tr::Tracker::create(config);
    if (!tracker.ok()) return 2;
    const auto start = Clock::now();
    for (int f = 0; f < frames; ++f) {
      const auto tracks = tracker->update(video[f], f * kFrameNs);
      if (f == frames - 1) {
        confirmed = 0;
        for (const auto& t : tracks) confirmed += t.state == tr::TrackState::kConfirmed ? 1 : 0;
      }
    }
    best_pipeline = std::min(best_pipeline, secondsSince(start));
  }
  double best_mog2 = 1e30, best_blur = 1e30;
  for (int r = 0; r < repeat; ++r) {
    auto mog2 = cv::createBackgroundSubtractorMOG2(300, 16, true);
    cv::Mat mask, gray, blurred;
    auto start = Clock::now();
    for (int f = 0; f < frames; ++f) mog2->apply(video[f], mask);
    best_mog2 = std::min(best_mog2, secondsSince(start));
    start = Clock::now();
    for (int f = 0; f < frames; ++f) {
      cv::cvtColor(video[f], gray, cv::COLOR_BGR2GRAY);
      cv::GaussianBlur(gray, blurred, cv::Size(5, 5), 1.2);
    }
    best_blur = std::min(best_blur, secondsSince(start));
  }
  const double fps = frames / best_pipeline, fps_mog2 = frames / best_mog2, fps_blur = frames / best_blur;
  std::printf("bench_tracker_speed: 640x480, 8 walkers, %d frames, best of %d, one core\n", frames, repeat);
  std::printf("  pipeline (Tracker::update, defaults)   %8.1f frames/s  %6.3f ms/frame  (%zu confirmed tracks at the end)\n",
              fps, 1e3 / fps, confirmed);
  std::printf("  baseline: MOG2 apply, full BGR frame   %8.1f frames/s  pipeline/baseline = %.2f\n", fps_mog2, fps / fps_mog2);
  std::printf("  baseline: cvtColor + GaussianBlur 5x5  %8.1f frames/s  pipeline/baseline = %.2f\n", fps_blur, fps / fps_blur);
  std::printf("  target: pipeline >= 200 frames/s: %s\n", fps >= 200 ? "met" : "MISSED");

  // 2. Windowed multi-scale search against full-frame matchTemplate.
  const int f0 = frames / 2;
  cv::Mat gray;
  cv::cvtColor(video[f0], gray, cv::COLOR_BGR2GRAY);
  cv::GaussianBlur(gray, gray, cv::Size(5, 5), 1.2);
  cv::Mat next;
  cv::cvtColor(video[f0 + 1], next, cv::COLOR_BGR2GRAY);
  cv::GaussianBlur(next, next, cv::Size(5, 5), 1.2);
  const panoptes::config::TrackerConfig defaults;
  tr::SearchSettings settings;
  settings.scale_levels = defaults.scale_levels();
  settings.scale_step = defaults.scale_step();
  settings.max_template_area = max_template_area >= 0 ? max_template_area : defaults.max_template_area();
  settings.scale_margin = defaults.scale_margin();
  struct Target {
    cv::Mat templ;
    cv::Rect2d box;
    cv::Rect window;
  };
  std::vector<Target> targets;
  for (const auto& t : truth[f0]) {
    const cv::Rect r = cv::Rect(t.box) & cv::Rect(0, 0, gray.cols, gray.rows);
    if (r.area() < 100) continue;
    const double grow = std::pow(settings.scale_step, settings.scale_levels) - 1.0;
    const double mx = defaults.min_search_px() + grow * r.width / 2, my = defaults.min_search_px() + grow * r.height / 2;
    targets.push_back({gray(r).clone(), cv::Rect2d(r),
                       cv::Rect(cv::Point(static_cast<int>(r.x - mx), static_cast<int>(r.y - my)),
                                cv::Point(static_cast<int>(r.br().x + mx), static_cast<int>(r.br().y + my)))});
  }
  std::vector<tr::TemplateSearch> searches(targets.size());
  const int rounds = 20;
  double best_window = 1e30, best_full = 1e30;
  int found = 0;
  for (int r = 0; r < repeat; ++r) {
    auto start = Clock::now();
    for (int k = 0; k < rounds; ++k) {
      found = 0;
      for (std::size_t i = 0; i < targets.size(); ++i) {
        const auto m = searches[i].search(next, targets[i].templ, targets[i].box.size(), targets[i].window, settings);
        if (m && tr::iou(m->box, cv::Rect2d(truth[f0 + 1][i].box)) > 0.5) ++found;
      }
    }
    best_window = std::min(best_window, secondsSince(start) / rounds);
    cv::Mat result, scaled;
    start = Clock::now();
    for (int k = 0; k < std::max(1, rounds / 5); ++k) {
      for (const auto& t : targets) {
        for (int level = -settings.scale_levels; level <= settings.scale_levels; ++level) {
          const double sc = std::pow(settings.scale_step, level);
          cv::resize(t.templ, scaled, cv::Size(), sc, sc, cv::INTER_LINEAR);
          cv::matchTemplate(next, scaled, result, cv::TM_CCOEFF_NORMED);
          double hi = 0;
          cv::minMaxLoc(result, nullptr, &hi);
        }
      }
    }
    best_full = std::min(best_full, secondsSince(start) / std::max(1, rounds / 5));
  }
  const double ratio = best_full / best_window;
  std::printf("  windowed multi-scale search, %zu targets x %d scales  %8.3f ms  (%d of %zu found at IoU > 0.5)\n",
              targets.size(), 2 * settings.scale_levels + 1, best_window * 1e3, found, targets.size());
  std::printf("  baseline: matchTemplate over the full frame, same    %8.3f ms  baseline/windowed = %.1fx\n",
              best_full * 1e3, ratio);
  std::printf("  target: windowed >= 20x faster: %s\n", ratio >= 20 ? "met" : "MISSED");
  return 0;
}
