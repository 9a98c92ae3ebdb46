// bench_sim_render: live synthetic rendering rate at 640x480 on one core,
// beside baselines measured in the same run (this machine is shared and
// noisy, so the ratios are what to compare):
//   copy:  a plain copy of a 640x480 BGR frame (the floor of any renderer)
//   warp:  cv::warpPerspective of a ground texture once per frame (what a
//          renderer that re-warped the static ground every frame would pay)
//
//   bench_sim_render [--seconds S]   (default 3; per measurement)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "panoptes/sim/world.hpp"

namespace {

using Clock = std::chrono::steady_clock;

template <typename F>
double rate(double seconds, F&& step) {
  long n = 0;
  const auto start = Clock::now();
  double el = 0;
  do {
    for (int i = 0; i < 8; ++i) step(n++);
    el = std::chrono::duration<double>(Clock::now() - start).count();
  } while (el < seconds);
  return static_cast<double>(n) / el;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: bench_sim_render [--seconds S]\n");
      return 2;
    }
  }
  if (!(seconds > 0)) {
    std::fprintf(stderr, "bench_sim_render: --seconds must be > 0\n");
    return 2;
  }
  cv::setNumThreads(1);
  std::string error;
  auto world = panoptes::sim::World::create(panoptes::sim::standardScenario(), &error);
  if (!world) {
    std::fprintf(stderr, "bench_sim_render: %s\n", error.c_str());
    return 1;
  }
  const int frames = world->frameCount();
  const std::size_t cams = world->cameras().size();
  cv::Mat out;
  // Every camera in turn, over the whole scenario (busy and quiet frames).
  const double render = rate(seconds, [&](long n) {
    world->render(static_cast<std::size_t>(n) % cams, static_cast<int>((n / static_cast<long>(cams)) % frames), out);
  });
  std::vector<panoptes::sim::GroundTruthBox> boxes;
  const double render_gt = rate(seconds, [&](long n) {
    world->render(static_cast<std::size_t>(n) % cams, static_cast<int>((n / static_cast<long>(cams)) % frames), out,
                  &boxes);
  });

  cv::Mat src(480, 640, CV_8UC3), dst;
  cv::randu(src, 0, 255);
  const double copy = rate(seconds, [&](long n) {
    src.copyTo(dst);
    dst.at<cv::Vec3b>(0, 0)[0] = static_cast<uchar>(n);
  });
  cv::Mat ground(1024, 1024, CV_8UC3);
  cv::randu(ground, 0, 255);
  const cv::Point2f s[] = {{0, 0}, {1023, 0}, {1023, 1023}, {0, 1023}};
  const cv::Point2f d[] = {{200, 100}, {440, 100}, {639, 479}, {0, 479}};
  const cv::Mat h = cv::getPerspectiveTransform(s, d);
  const double warp = rate(seconds, [&](long) { cv::warpPerspective(ground, dst, h, cv::Size(640, 480)); });

  std::printf("bench_sim_render: 640x480, one core, standard scenario (%zu cameras, %d frames)\n", cams, frames);
  std::printf("  %-34s %9.1f frames/s\n", "render (live synthetic source)", render);
  std::printf("  %-34s %9.1f frames/s\n", "render + ground-truth boxes", render_gt);
  std::printf("  %-34s %9.1f frames/s   render/copy = %.3f\n", "baseline: BGR frame copy", copy, render / copy);
  std::printf("  %-34s %9.1f frames/s   render/warp = %.3f\n", "baseline: warpPerspective ground", warp,
              render / warp);
  std::printf("  target >= 120 frames/s: %s\n", render >= 120 ? "met" : "NOT met");
  return 0;
}
