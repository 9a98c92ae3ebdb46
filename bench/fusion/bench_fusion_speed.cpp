// bench_fusion_speed: time of one fusion step for 1..16 cameras and 1..64
// targets (synthetic: cameras on a ring looking at the centre, targets on a
// grid 1.3 m apart walking small circles, boxes of the default body model
// with 0.5 px noise on each edge, every camera sees
// every target). Observations are generated before timing; the time is the
// mean of Fusion::fuse over the steady-state steps (all targets confirmed),
// on one thread.
//
// Baselines measured in the same run: the 1-camera/1-target step, and
// cv::triangulatePoints over the same targets' foot points in two of the
// cameras (OpenCV's plain linear two-view triangulation, no association or
// tracking). Exit code 1 with --check when 8 cameras x 32 targets > 1 ms.

#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "panoptes/fusion/fusion.hpp"
#include "panoptes/fusion/triangulation.hpp"

using namespace panoptes::fusion;
namespace geometry = panoptes::geometry;

namespace {

constexpr double kFps = 15;
constexpr Nanos kStart = 1'700'000'000'000'000'000;

std::vector<geometry::CameraModel> ring(int n) {
  std::vector<geometry::CameraModel> rig;
  const cv::Matx33d K(800, 0, 640, 0, 800, 360, 0, 0, 1);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * CV_PI * i / n + 0.3;
    rig.push_back(*geometry::cameraLookingAt("cam" + std::to_string(i + 1), K, {-0.1, 0.01, 0, 0, 0},
                                   {14 * std::cos(a), 14 * std::sin(a), 6}, {0, 0, 0}, {1280, 720}));
  }
  return rig;
}

cv::Point2d targetAt(int k, int m, double s) {
  const int side = static_cast<int>(std::ceil(std::sqrt(m)));
  const double spacing = 1.3;
  const double cx = (k % side - (side - 1) / 2.0) * spacing, cy = (k / side - (side - 1) / 2.0) * spacing;
  const double phase = 0.7 * k;
  return {cx + 0.25 * std::cos(0.8 * s + phase), cy + 0.25 * std::sin(0.8 * s + phase)};
}

std::vector<Observations> generate(const std::vector<geometry::CameraModel>& rig, int m, int steps, std::mt19937& rng) {
  std::normal_distribution<double> noise(0, 0.5);
  const panoptes::config::FusionConfig defaults;
  const BodyModel body{defaults.body_radius_m(), defaults.foot_radius_m()};
  std::vector<Observations> all(static_cast<std::size_t>(steps));
  for (int k = 0; k < steps; ++k) {
    const double s = k / kFps;
    for (std::size_t c = 0; c < rig.size(); ++c) {
      CameraTracks f;
      f.camera_id = rig[c].id();
      f.capture_time_ns = kStart + static_cast<Nanos>(std::llround(s * 1e9));
      for (int t = 0; t < m; ++t) {
        const cv::Point2d g = targetAt(t, m, s);
        const auto box = bodyBox(rig[c], g, 1.75, body);
        const auto later = bodyBox(rig[c], targetAt(t, m, s + 0.01), 1.75, body);
        Track2D tr;
        tr.id = static_cast<std::uint64_t>(t + 1);
        const double x0 = box->x + noise(rng), x1 = box->br().x + noise(rng);
        const double y0 = box->y + noise(rng), y1 = box->br().y + noise(rng);
        tr.box = {x0, y0, x1 - x0, y1 - y0};
        tr.foot = {(x0 + x1) / 2, y1};
        tr.velocity = (cv::Point2d(later->x + later->width / 2, later->br().y) -
                       cv::Point2d(box->x + box->width / 2, box->br().y)) * 100.0;
        f.tracks.push_back(tr);
      }
      all[static_cast<std::size_t>(k)].push_back(std::move(f));
    }
  }
  return all;
}

// This thread's CPU time: the machines these run on are shared, and wall
// time counts the time other processes hold the core.
double cpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

struct Result {
  double step_us = 0;  // CPU time
  double wall_us = 0;
  std::size_t confirmed = 0;
};

Result timeFusion(int n, int m, int warmup, int timed, std::mt19937& rng) {
  const auto rig = ring(n);
  const auto frames = generate(rig, m, warmup + timed, rng);
  auto fusion = Fusion::create({}, rig);
  if (!fusion) {
    std::fprintf(stderr, "%s\n", fusion.error().str().c_str());
    std::exit(2);
  }
  Result r;
  for (int k = 0; k < warmup; ++k)
    fusion->fuse(frames[static_cast<std::size_t>(k)], frames[static_cast<std::size_t>(k)][0].capture_time_ns);
  Targets last;
  const double t0 = cpuUs();
  const auto w0 = std::chrono::steady_clock::now();
  for (int k = warmup; k < warmup + timed; ++k) {
    last = fusion->fuse(frames[static_cast<std::size_t>(k)], frames[static_cast<std::size_t>(k)][0].capture_time_ns);
  }
  r.step_us = (cpuUs() - t0) / timed;
  r.wall_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - w0).count() / timed;
  for (const auto& t : last.targets) r.confirmed += t.state == TargetState::kConfirmed;
  return r;
}

// cv::triangulatePoints of m foot points in cameras 1 and 2 (undistorted
// with cv::undistortPoints first, as fusion does), per call.
double timeOpenCvTriangulation(int m, int repeats) {
  const auto rig = ring(2);
  std::vector<cv::Point2d> p1, p2;
  for (int t = 0; t < m; ++t) {
    const cv::Point2d g = targetAt(t, m, 0);
    p1.push_back(*rig[0].project({g.x, g.y, 0}));
    p2.push_back(*rig[1].project({g.x, g.y, 0}));
  }
  auto projection = [](const geometry::CameraModel& c) {
    cv::Matx34d P;
    for (int r = 0; r < 3; ++r) {
      for (int k = 0; k < 3; ++k) P(r, k) = c.R()(r, k);
      P(r, 3) = c.t()[r];
    }
    return P;
  };
  const cv::Matx34d P1 = projection(rig[0]), P2 = projection(rig[1]);
  double sink = 0;
  const double t0 = cpuUs();
  for (int i = 0; i < repeats; ++i) {
    std::vector<cv::Point2d> n1, n2;
    cv::undistortPoints(p1, n1, rig[0].K(), rig[0].distortion());
    cv::undistortPoints(p2, n2, rig[1].K(), rig[1].distortion());
    cv::Mat X;
    cv::triangulatePoints(P1, P2, n1, n2, X);
    sink += X.at<double>(0, 0);
  }
  if (sink == 12345.678) std::printf(" ");
  return (cpuUs() - t0) / repeats;
}

}  // namespace

int main(int argc, char** argv) {
  bool brief = false, check = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--brief")) brief = true;
    else if (!std::strcmp(argv[i], "--check")) check = true;
    else {
      std::fprintf(stderr, "usage: bench_fusion_speed [--brief] [--check]\n");
      return 2;
    }
  }
  const int warmup = 15, timed = brief ? 30 : 300;
  const std::vector<int> camera_counts = {1, 2, 4, 8, 16};
  const std::vector<int> target_counts = {1, 4, 16, 32, 64};
  std::mt19937 rng(1);

  const double base_us = timeFusion(1, 1, warmup, brief ? 200 : 2000, rng).step_us;
  std::printf("bench_fusion_speed: mean Fusion::fuse step (thread CPU time), one thread, %d timed steps per cell\n",
              timed);
  std::printf("baseline: 1 camera x 1 target step = %.2f us\n\n", base_us);
  std::printf("step time, us (ratio to the 1x1 step)\n%9s", "cams\\tgts");
  for (int m : target_counts) std::printf("  %16d", m);
  std::printf("\n");
  double at_8x32 = 0, at_8x32_wall = 0;
  std::vector<std::vector<double>> table;
  for (int n : camera_counts) {
    std::printf("%9d", n);
    auto& row = table.emplace_back();
    for (int m : target_counts) {
      const Result r = timeFusion(n, m, warmup, timed, rng);
      row.push_back(r.step_us);
      std::printf("  %8.1f (%5.0fx)", r.step_us, r.step_us / base_us);
      if (r.confirmed != static_cast<std::size_t>(m))
        std::printf("!%zu", r.confirmed);  // not all targets confirmed: the cell is not steady state
      if (n == 8 && m == 32) {
        at_8x32 = r.step_us;
        at_8x32_wall = r.wall_us;
      }
    }
    std::printf("\n");
  }
  std::printf("\nper observation (step / (cameras x targets)), us\n%9s", "cams\\tgts");
  for (int m : target_counts) std::printf("  %8d", m);
  std::printf("\n");
  for (std::size_t i = 0; i < camera_counts.size(); ++i) {
    std::printf("%9d", camera_counts[i]);
    for (std::size_t j = 0; j < target_counts.size(); ++j)
      std::printf("  %8.2f", table[i][j] / (camera_counts[i] * target_counts[j]));
    std::printf("\n");
  }
  std::printf("\nbaseline: cv::undistortPoints + cv::triangulatePoints, 2 views (no association, no tracking)\n");
  for (std::size_t j = 0; j < target_counts.size(); ++j) {
    const int m = target_counts[j];
    const double cv_us = timeOpenCvTriangulation(m, brief ? 200 : 2000);
    std::printf("  %2d targets: %7.1f us; fusion 2 cameras %7.1f us = %.1fx\n", m, cv_us, table[1][j],
                table[1][j] / cv_us);
  }
  const bool pass = at_8x32 <= 1000;
  std::printf("\n8 cameras x 32 targets: %.1f us CPU per step (wall %.1f us) (target <= 1000 us): %s\n", at_8x32,
              at_8x32_wall, pass ? "met" : "NOT met");
  return check && !pass ? 1 : 0;
}
