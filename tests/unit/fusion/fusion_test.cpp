#include "panoptes/fusion/fusion.hpp"

#include <functional>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "panoptes/fusion/time_alignment.hpp"
#include "scene.hpp"

namespace panoptes::fusion {
namespace {

using testing::atSeconds;
using testing::observe;
using testing::ringRig;

struct Walker {
  std::function<cv::Point2d(double)> at;  // ground position at time s
  cv::Point2d velocity(double s) const { return (at(s + 1e-3) - at(s - 1e-3)) / 2e-3; }
};

// Which 2-D track id camera c gives walker w at time s (0: not seen).
using Visibility = std::function<std::uint64_t(std::size_t camera, std::size_t walker, double s)>;

std::uint64_t alwaysSeen(std::size_t camera, std::size_t walker, double) {
  return 100 * (camera + 1) + walker + 1;
}

CameraTracks frameOf(const std::vector<geometry::CameraModel>& rig, std::size_t c, const std::vector<Walker>& walkers,
                     double s, const Visibility& visible) {
  CameraTracks f;
  f.camera_id = rig[c].id();
  f.capture_time_ns = atSeconds(s);
  for (std::size_t w = 0; w < walkers.size(); ++w) {
    const std::uint64_t id = visible(c, w, s);
    if (id == 0) continue;
    if (auto t = observe(rig[c], walkers[w].at(s), id, walkers[w].velocity(s))) f.tracks.push_back(*t);
  }
  return f;
}

Fusion makeFusion(std::vector<geometry::CameraModel> rig, config::FusionConfig cfg = {}) {
  auto f = Fusion::create(cfg, std::move(rig));
  EXPECT_TRUE(f.ok()) << f.error().str();
  return std::move(f).value();
}

const Target* nearest(const Targets& out, const cv::Point2d& p, double within_m) {
  const Target* best = nullptr;
  double best_d = within_m;
  for (const auto& t : out.targets) {
    if (t.state != TargetState::kConfirmed && t.state != TargetState::kCoasting) continue;
    const double d = std::hypot(t.position.x - p.x, t.position.y - p.y);
    if (d <= best_d) {
      best = &t;
      best_d = d;
    }
  }
  return best;
}

std::size_t live(const Targets& out) {
  std::size_t n = 0;
  for (const auto& t : out.targets) n += t.state == TargetState::kConfirmed || t.state == TargetState::kCoasting;
  return n;
}

// Runs `seconds` at `fps` with every camera in step; returns for each
// walker the global ids it was given (after the first `settle_s`).
std::vector<std::set<std::uint64_t>> run(Fusion& fusion, const std::vector<geometry::CameraModel>& rig,
                                         const std::vector<Walker>& walkers, const Visibility& visible,
                                         double seconds, double fps = 15, double settle_s = 0.5,
                                         double match_m = 0.3, std::vector<Targets>* all = nullptr) {
  std::vector<std::set<std::uint64_t>> ids(walkers.size());
  const int steps = static_cast<int>(seconds * fps);
  for (int k = 0; k < steps; ++k) {
    const double s = k / fps;
    Observations obs;
    for (std::size_t c = 0; c < rig.size(); ++c) obs.push_back(frameOf(rig, c, walkers, s, visible));
    const Targets out = fusion.fuse(obs, atSeconds(s));
    if (all) all->push_back(out);
    if (s < settle_s) continue;
    for (std::size_t w = 0; w < walkers.size(); ++w) {
      const Target* t = nearest(out, walkers[w].at(s), match_m);
      EXPECT_NE(t, nullptr) << "walker " << w << " not tracked at t=" << s;
      if (t) ids[w].insert(t->global_id);
    }
  }
  return ids;
}

// The global id of walker `w` at time s in the outputs `all` of a run at
// 15 fps: the live target within 0.3 m of it (0: none).
std::uint64_t globalIdNear(const std::vector<Targets>& all, const Walker& w, double s) {
  const Target* t = nearest(all.at(static_cast<std::size_t>(std::lround(s * 15))), w.at(s), 0.3);
  return t ? t->global_id : 0;
}

TEST(FusionTracking, StandingTargetIsExactAndConfirmed) {
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(1.5, -2); }}};
  std::vector<Targets> all;
  const auto ids = run(fusion, rig, walkers, alwaysSeen, 1.0, 15, 0.2, 0.3, &all);
  ASSERT_EQ(ids[0].size(), 1u);
  EXPECT_EQ(*ids[0].begin(), 1u);  // global ids start at 1
  // Lifecycle: tentative for confirm_hits - 1 steps, then confirmed.
  EXPECT_EQ(all[0].targets.at(0).state, TargetState::kTentative);
  EXPECT_EQ(all[1].targets.at(0).state, TargetState::kTentative);
  EXPECT_EQ(all[2].targets.at(0).state, TargetState::kConfirmed);
  const Target& last = all.back().targets.at(0);
  // Exact projections of a standing target: the filter converges on the
  // exact point; 1 mm allows for its steady state after 15 steps.
  EXPECT_NEAR(last.position.x, 1.5, 1e-3);
  EXPECT_NEAR(last.position.y, -2, 1e-3);
  EXPECT_EQ(last.position.z, 0);
  // The body-model offset is recomputed from the estimated height in two
  // fixed-point rounds; what is left is thousandths of a pixel.
  EXPECT_LT(last.residual_px, 0.01);
  EXPECT_EQ(last.cameras.size(), 4u);
  EXPECT_EQ(last.tracks.size(), 4u);
  // Height from the box tops: exact head projections here, so within 2 cm.
  EXPECT_NEAR(last.height_m, 1.7, 0.02);
  EXPECT_EQ(last.first_seen_ns, atSeconds(0));
  EXPECT_EQ(all.back().step, all.size());
}

TEST(FusionTracking, BoxCutByTheImageEdgeIsNoGroundPoint) {
  // One camera sees the walker whole; a second, 4.6 m away, sees all but
  // its feet (they are below its image, the box reaches the bottom row). That box's bottom centre is no foot: were it taken, the walker
  // would be placed nearer that camera or get a second target there.
  auto rig = ringRig(2);
  Fusion fusion = makeFusion(rig);
  const cv::Vec3d eye = rig[1].center();
  const cv::Vec2d towards = cv::normalize(cv::Vec2d(-eye[0], -eye[1]));
  const cv::Point2d at(eye[0] + 4.6 * towards[0], eye[1] + 4.6 * towards[1]);
  const cv::Size image = rig[1].imageSize();
  const auto body = bodyBox(rig[1], at, 1.7, testing::defaultBody());
  ASSERT_TRUE(body);
  ASSERT_GT(body->br().y, image.height) << "the feet are out of view";
  ASSERT_LT(body->y, image.height - 150) << "most of the body is in view";
  for (int k = 0; k < 15; ++k) {
    const double s = k / 15.0;
    Observations obs;
    auto whole = observe(rig[0], at, 1);
    ASSERT_TRUE(whole);
    obs.push_back({rig[0].id(), 0, atSeconds(s), {*whole}});
    Track2D cut;
    cut.id = 2;
    cut.box = *body & cv::Rect2d(0, 0, image.width, image.height);
    cut.foot = {cut.box.x + cut.box.width / 2, cut.box.br().y};
    obs.push_back({rig[1].id(), 0, atSeconds(s), {cut}});
    const Targets out = fusion.fuse(obs, atSeconds(s));
    if (k < 3) continue;
    ASSERT_EQ(live(out), 1u) << "step " << k;
    const Target* t = nearest(out, at, 0.05);
    ASSERT_NE(t, nullptr) << "step " << k;
    EXPECT_EQ(t->cameras, std::vector<std::string>{rig[0].id()}) << "only the camera that sees the feet";
  }
}

TEST(FusionTracking, BodyModelRemovesTheFootPointBias) {
  // Box bottom centres of a 0.25 m body are not the ground point's
  // projection: taken as is they put the target 10-20 cm off towards each
  // camera (on a ring of 4 cameras the shifts partly cancel, > 3 cm is
  // left). With the body model the error is below 1 cm.
  auto rig = ringRig(4);
  const cv::Point2d at(2, -1);
  const std::vector<Walker> walkers = {{[at](double) { return at; }}};
  config::FusionConfig naive;
  naive.set_body_radius_m(0);
  naive.set_foot_radius_m(0);
  Fusion corrected = makeFusion(rig);
  Fusion plain = makeFusion(rig, naive);
  std::vector<Targets> a, b;
  run(corrected, rig, walkers, alwaysSeen, 1.0, 15, 0.2, 0.3, &a);
  run(plain, rig, walkers, alwaysSeen, 1.0, 15, 0.2, 0.3, &b);
  const cv::Point3d& good = a.back().targets.at(0).position;
  const cv::Point3d& biased = b.back().targets.at(0).position;
  EXPECT_LT(std::hypot(good.x - at.x, good.y - at.y), 0.01);
  EXPECT_GT(b.back().targets.at(0).residual_px, 1.0);  // the naive views disagree
  EXPECT_GT(std::hypot(biased.x - at.x, biased.y - at.y), 0.03) << biased;
}

TEST(FusionTracking, SingleCameraFallbackHasLargerCovariance) {
  auto rig = ringRig(3);
  const cv::Point2d at(0.5, 0.5);
  const std::vector<Walker> walkers = {{[at](double) { return at; }}};
  Fusion many = makeFusion(rig);
  // The site of one camera (with more, the others' clear views of the
  // walker would contradict it).
  const std::vector<geometry::CameraModel> first = {rig[0]};
  Fusion one = makeFusion(first);
  std::vector<Targets> a, b;
  run(many, rig, walkers, alwaysSeen, 1.0, 15, 0.2, 0.3, &a);
  run(one, first, walkers, alwaysSeen, 1.0, 15, 0.2, 0.3, &b);
  const Target& m = a.back().targets.at(0);
  const Target& s = b.back().targets.at(0);
  EXPECT_EQ(s.cameras, std::vector<std::string>{"cam1"});
  EXPECT_EQ(s.state, TargetState::kConfirmed) << "one camera can see the point: one confirms it";
  // Exact pixels: even one camera puts the target on its ray's ground point.
  EXPECT_NEAR(s.position.x, at.x, 1e-3);
  EXPECT_NEAR(s.position.y, at.y, 1e-3);
  EXPECT_GT(s.covariance[0] + s.covariance[4], 2 * (m.covariance[0] + m.covariance[4]));
  EXPECT_GT(s.height_m, 1.6);  // height through the vertical above the ground point
  EXPECT_LT(s.height_m, 1.8);
}

TEST(FusionTracking, CoastsThenDeletedOnceAfterMaxCoast) {
  auto rig = ringRig(2);
  config::FusionConfig cfg;
  cfg.set_max_coast_s(0.5);
  Fusion fusion = makeFusion(rig, cfg);
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(-1 + 0.5 * s, 0); }}};
  std::vector<Targets> all;
  // Seen for 1 s, then hidden: its 2-D trackers coast it (their boxes are
  // predictions, no measurement, but the cameras do not contradict it).
  for (int k = 0; k < 20; ++k) {
    const double s = k / 10.0;
    Observations obs;
    for (std::size_t c = 0; c < rig.size(); ++c) {
      obs.push_back(frameOf(rig, c, walkers, s, alwaysSeen));
      if (s >= 1.0)
        for (Track2D& t : obs.back().tracks) t.state = TrackState::kCoasting;
    }
    all.push_back(fusion.fuse(obs, atSeconds(s)));
  }
  int deleted = 0;
  for (std::size_t k = 0; k < all.size(); ++k) {
    const double s = k / 10.0;
    for (const auto& t : all[k].targets) {
      if (t.state == TargetState::kDeleted) ++deleted;
      if (s >= 1.0 && s <= 1.45) {
        EXPECT_EQ(t.state, TargetState::kCoasting) << s;
        // Coasting moves on with the velocity: 0.5 m/s.
        EXPECT_NEAR(t.position.x, -1 + 0.5 * s, 0.05) << s;
        EXPECT_TRUE(t.cameras.empty());
      }
    }
    if (s > 1.6) {
      EXPECT_TRUE(all[k].targets.empty()) << s;
    }
  }
  EXPECT_EQ(deleted, 1);
}

TEST(FusionAssociation, TwoTargetsCrossingKeepTheirIds) {
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  // Two walkers on crossing diagonals at 1.4 m/s, passing 0.35 m apart at
  // t = 2.5 s (shoulder to shoulder).
  const std::vector<Walker> walkers = {
      {[](double s) { return cv::Point2d(-3.5 + 1.4 * s, -3.5 + 1.4 * s + 0.175); }},
      {[](double s) { return cv::Point2d(-3.5 + 1.4 * s, 3.5 - 1.4 * s - 0.175); }}};
  std::vector<Targets> all;
  const auto ids = run(fusion, rig, walkers, alwaysSeen, 5.0, 15, 0.3, 0.15, &all);
  ASSERT_EQ(ids[0].size(), 1u);
  ASSERT_EQ(ids[1].size(), 1u);
  EXPECT_NE(*ids[0].begin(), *ids[1].begin());
  for (const auto& out : all) EXPECT_LE(live(out), 2u);
}

TEST(FusionAssociation, CrossingWithSameTimeMeetingAndOcclusion) {
  // The walkers meet at the same point (0.3 m apart) while camera 1 sees
  // only one merged box of them: it loses the second walker for 0.6 s and
  // then gives it a new 2-D id. Global ids stay.
  auto rig = ringRig(3);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(-3 + 1.2 * s, 0.15); }},
                                       {[](double s) { return cv::Point2d(3 - 1.2 * s, -0.15); }}};
  const Visibility visible = [](std::size_t c, std::size_t w, double s) -> std::uint64_t {
    if (c == 0 && w == 1) {
      if (s > 2.2 && s < 2.8) return 0;
      if (s >= 2.8) return 999;
    }
    return alwaysSeen(c, w, s);
  };
  const auto ids = run(fusion, rig, walkers, visible, 5.0, 15, 0.3, 0.2);
  EXPECT_EQ(ids[0].size(), 1u);
  EXPECT_EQ(ids[1].size(), 1u);
  EXPECT_NE(*ids[0].begin(), *ids[1].begin());
}

TEST(FusionAssociation, MeetAndTurnBackKeepsIdsThroughTrackMemory) {
  // Two walkers meet head-on (10 cm apart) and both turn back. Positions
  // alone cannot tell them apart at the turn (each constant-velocity
  // prediction lands nearer the other walker), the 2-D trackers can: the
  // remembered (camera, track id) -> target keeps the ids.
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(-0.05 - 1.4 * std::abs(s - 2.5), 0); }},
                                       {[](double s) { return cv::Point2d(0.05 + 1.4 * std::abs(s - 2.5), 0); }}};
  std::vector<Targets> all;
  run(fusion, rig, walkers, alwaysSeen, 5.0, 15, 0.3, 0.5, &all);
  // Ids well before and well after the meeting (walkers 1.4 m apart or more).
  const auto idAt = [&](std::size_t w, double s) { return globalIdNear(all, walkers[w], s); };
  EXPECT_NE(idAt(0, 2.0), 0u);
  EXPECT_NE(idAt(0, 2.0), idAt(1, 2.0));
  EXPECT_EQ(idAt(0, 2.0), idAt(0, 3.0));
  EXPECT_EQ(idAt(1, 2.0), idAt(1, 3.0));
  EXPECT_EQ(idAt(0, 2.0), idAt(0, 4.5));
  for (const auto& out : all) EXPECT_LE(live(out), 2u);
}

// Two narrow cameras 6 m high, side by side looking north at x = -centre
// and x = +centre: along y = 1 each sees a whole body within 1.13 m of its
// centre line and nothing of the other's side.
std::vector<geometry::CameraModel> adjacentRig(double centre) {
  const cv::Matx33d K(2400, 0, 640, 0, 2400, 360, 0, 0, 1);
  std::vector<geometry::CameraModel> rig;
  for (double x : {-centre, centre}) {
    auto cam = geometry::cameraLookingAt("cam" + std::to_string(rig.size() + 1), K, {}, {x, -1.5, 6}, {x, 1, 0.85},
                                         {1280, 720});
    EXPECT_TRUE(cam.ok()) << cam.error().str();
    rig.push_back(*cam);
  }
  return rig;
}

TEST(FusionAssociation, GlobalIdSurvivesHandOverBetweenCameras) {
  // Camera 1 sees x < 0, camera 2 sees x > 0 (adjacent views, no overlap):
  // the walker leaves one view as it enters the other.
  auto rig = adjacentRig(1.13);
  ASSERT_TRUE(observe(rig[0], {-0.1, 1}, 1) && !observe(rig[1], {-0.1, 1}, 1));
  ASSERT_TRUE(observe(rig[1], {0.1, 1}, 1) && !observe(rig[0], {0.1, 1}, 1));
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(-2 + 0.8 * s, 1); }}};
  std::vector<Targets> all;
  // Where its whole body is in neither view (its boxes cut by the edges)
  // it may be missed for a few steps.
  const auto ids = run(fusion, rig, walkers, alwaysSeen, 5.0, 15, 0.3, 0.5, &all);
  EXPECT_EQ(ids[0].size(), 1u);
  bool seen_by_first = false, seen_by_second = false;
  for (const auto& out : all)
    for (const auto& t : out.targets) {
      seen_by_first = seen_by_first || (t.cameras == std::vector<std::string>{"cam1"});
      seen_by_second = seen_by_second || (t.cameras == std::vector<std::string>{"cam2"});
    }
  EXPECT_TRUE(seen_by_first && seen_by_second);
}

TEST(FusionAssociation, GlobalIdSurvivesHandOverAcrossABlindGap) {
  // Nobody sees the walker for 1.2 s between the two views (x from -0.47
  // to 0.47, < max_coast_s): it coasts and camera 2's new track joins it.
  auto rig = adjacentRig(1.6);
  ASSERT_FALSE(observe(rig[0], {-0.4, 1}, 1) || observe(rig[1], {-0.4, 1}, 1) || observe(rig[0], {0.4, 1}, 1) ||
               observe(rig[1], {0.4, 1}, 1));
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(-2.5 + 0.8 * s, 1); }}};
  std::vector<std::set<std::uint64_t>> ids(1);
  for (int k = 0; k < 75; ++k) {
    const double s = k / 15.0;
    Observations obs;
    for (std::size_t c = 0; c < rig.size(); ++c) obs.push_back(frameOf(rig, c, walkers, s, alwaysSeen));
    const Targets out = fusion.fuse(obs, atSeconds(s));
    if (const Target* t = nearest(out, walkers[0].at(s), 0.5)) ids[0].insert(t->global_id);
  }
  EXPECT_EQ(ids[0].size(), 1u);
}

TEST(FusionAssociation, GlobalIdSurvivesOneCameraLosingTheTarget) {
  auto rig = ringRig(3);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(2 * std::cos(0.5 * s), 2 * std::sin(0.5 * s)); }},
                                       {[](double) { return cv::Point2d(-2, 0.5); }}};
  // Camera 2 loses walker 0 between 1 s and 2 s and then re-acquires it
  // with a new 2-D id; camera 3 swaps ids of its two tracks' (a tracker
  // restart) at 3 s.
  const Visibility visible = [](std::size_t c, std::size_t w, double s) -> std::uint64_t {
    if (c == 1 && w == 0) {
      if (s > 1 && s < 2) return 0;
      if (s >= 2) return 777;
    }
    if (c == 2 && s >= 3) return 5000 + w;
    return alwaysSeen(c, w, s);
  };
  const auto ids = run(fusion, rig, walkers, visible, 5.0);
  EXPECT_EQ(ids[0].size(), 1u);
  EXPECT_EQ(ids[1].size(), 1u);
}

TEST(FusionAssociation, WalkerNearACameraStaysOneTarget) {
  // A walker passing 3.5 m from a low camera (2.5 m high; its box about
  // 400 px high): its box bottom is the near edge of the feet and the gate
  // compares it with the box bottom the target's body would make there.
  // Compared with the projection of the ground point under a fixed 25 px
  // gate, the remembered view fell out of its gate every step and started
  // a duplicate.
  auto rig = ringRig(3);
  auto low = geometry::cameraLookingAt("cam4", testing::defaultK(), {}, {0, -4.5, 2.5}, {0, 0, 0.8}, {1280, 720});
  ASSERT_TRUE(low.ok());
  rig.push_back(*low);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(-1 + 0.7 * s, -1); }}};
  ASSERT_TRUE(observe(rig[3], walkers[0].at(0), 1) && observe(rig[3], walkers[0].at(3), 1));
  std::vector<Targets> all;
  const auto ids = run(fusion, rig, walkers, alwaysSeen, 3.0, 15, 0.3, 0.2, &all);
  EXPECT_EQ(ids[0].size(), 1u);
  for (std::size_t k = 0; k < all.size(); ++k) EXPECT_EQ(all[k].targets.size(), 1u) << "step " << k;
}

TEST(FusionAssociation, TwoPeopleStandingCloseAreNotMerged) {
  // Two people stand 0.45 m apart on the line from camera 2 to camera 4:
  // each of those cameras sees only the nearer one (the other is behind
  // it), cameras 1 and 3 see them side by side. Twice a second for two
  // steps cameras 1 and 3 miss the second one: the two targets are then
  // seen by disjoint cameras, closer than merge_distance_m, yet camera 1
  // would show them apart. They stay two targets with their ids.
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  const cv::Vec3d eye = rig[1].center();
  const cv::Point2d u = cv::Point2d(eye[0], eye[1]) / std::hypot(eye[0], eye[1]);
  const std::vector<Walker> walkers = {{[u](double) { return u * 0.225; }}, {[u](double) { return u * -0.225; }}};
  const Visibility visible = [](std::size_t c, std::size_t w, double s) -> std::uint64_t {
    if (c == 1 && w == 1) return 0;  // hidden behind walker 0
    if (c == 3 && w == 0) return 0;  // hidden behind walker 1
    const int step = static_cast<int>(std::lround(s * 15));
    if ((c == 0 || c == 2) && w == 1 && step % 8 >= 6) return 0;  // missed
    return alwaysSeen(c, w, s);
  };
  const auto ids = run(fusion, rig, walkers, visible, 4.0, 15, 0.5, 0.2);
  EXPECT_EQ(ids[0].size(), 1u);
  EXPECT_EQ(ids[1].size(), 1u);
  EXPECT_NE(*ids[0].begin(), *ids[1].begin());
}

TEST(FusionAssociation, ARunnerPassingAWalkerIsNotMergedIntoThem) {
  // A runner (4.5 m/s east) passes 0.1 m beside a walker (1.2 m/s west).
  // For the two steps nearest the passing, cameras 1 and 2 see only the
  // walker's box and cameras 3 and 4 only the runner's: two targets seen by
  // disjoint cameras, closer than merge_distance_m, one box in every
  // camera. Their velocities tell them apart: each keeps its id.
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  constexpr double kPass = 2.0;  // s
  const std::vector<Walker> walkers = {{[](double s) { return cv::Point2d(-1.2 * (s - kPass), 0.05); }},
                                       {[](double s) { return cv::Point2d(4.5 * (s - kPass), -0.05); }}};
  const Visibility visible = [](std::size_t c, std::size_t w, double s) -> std::uint64_t {
    if (std::abs(s - kPass) < 0.1 && (w == 0) != (c < 2)) return 0;
    return alwaysSeen(c, w, s);
  };
  const auto ids = run(fusion, rig, walkers, visible, 3.0, 15, 1.0, 0.3);
  EXPECT_EQ(ids[0].size(), 1u);
  EXPECT_EQ(ids[1].size(), 1u);
}

TEST(FusionAssociation, AStandingPersonTakesBackTheIdAPasserByCarriedAway) {
  // A stands at the origin; B walks past 0.1 m beside them at 1.3 m/s. As
  // their boxes part (t = 4 s) the trackers of cameras 1-3 swap: B's box
  // goes on with A's 2-D track ids. A, missed for a second by every
  // camera, comes back with new ones. Fusion follows the remembered
  // tracks, so A's target walks off with B and a new target is made where
  // A stands; once it has stood there for a second it takes A's id back.
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  constexpr double kSwap = 4.0;  // s
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(0, 0); }},
                                       {[](double s) { return cv::Point2d(1.3 * (s - kSwap), 0.1); }}};
  const Visibility visible = [](std::size_t c, std::size_t w, double s) -> std::uint64_t {
    if (s < kSwap) return alwaysSeen(c, w, s);
    if (w == 1) return alwaysSeen(c, c < 3 ? 0 : 1, s);
    return s < kSwap + 1.0 ? 0 : 900 + c;
  };
  std::vector<Targets> all;
  run(fusion, rig, walkers, visible, 8.0, 15, 10, 0.3, &all);  // settles after its end: no checks of its own
  const auto idAt = [&](std::size_t w, double s) { return globalIdNear(all, walkers[w], s); };
  const std::uint64_t a = idAt(0, 3.5);
  ASSERT_NE(a, 0u);
  ASSERT_NE(idAt(1, 3.5), 0u);
  EXPECT_EQ(idAt(0, 6.5), a);
  EXPECT_EQ(idAt(0, 7.9), a);
  EXPECT_NE(idAt(1, 6.5), a);
}

TEST(FusionAssociation, TwoPeopleStandingSideBySideAreNotMergedWhenOneIsPulledOntoTheOther) {
  // A and B stand 0.6 m apart. For a second cameras 1 and 2 lose A, and
  // their trackers go on with A's 2-D track ids on B's box (the box of a
  // passer-by, or of B, took A's track over); cameras 3 and 4 see B alone.
  // A's target is pulled onto B: two targets, disjoint cameras, one place,
  // one box in every camera. Each stood 4 s at its own place: two people,
  // not a duplicate. Then every camera sees both again, and each has kept
  // its id.
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  constexpr double kPull = 4.0;  // s
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(0, 0); }},
                                       {[](double) { return cv::Point2d(0.6, 0); }}};
  const Visibility visible = [](std::size_t c, std::size_t w, double s) -> std::uint64_t {
    if (s < kPull || s >= kPull + 1.0) return alwaysSeen(c, w, s);
    if (w == 0) return 0;
    return alwaysSeen(c, c < 2 ? 0 : 1, s);
  };
  std::vector<Targets> all;
  run(fusion, rig, walkers, visible, 8.0, 15, 10, 0.3, &all);  // settles after its end: no checks of its own
  const auto idAt = [&](std::size_t w, double s) { return globalIdNear(all, walkers[w], s); };
  const std::uint64_t a = idAt(0, 3.5), b = idAt(1, 3.5);
  ASSERT_NE(a, 0u);
  ASSERT_NE(b, 0u);
  ASSERT_NE(a, b);
  EXPECT_EQ(idAt(0, 6.5), a);
  EXPECT_EQ(idAt(1, 6.5), b);
  EXPECT_EQ(idAt(0, 7.9), a);
  EXPECT_EQ(idAt(1, 7.9), b);
}

TEST(FusionAssociation, RememberedViewsHaveAWiderGate) {
  // A standing walker's boxes in every camera jump by 0.55 m (a sidestep
  // between two steps, or the trackers re-fitting their boxes): beyond the
  // pixel gate of the target in the cameras that see the step from the
  // side, within the wider gate of views already known to be the target's.
  // No duplicate target starts from them.
  auto rig = ringRig(4);
  Fusion fusion = makeFusion(rig);
  const cv::Vec3d eye = rig[0].center();
  const cv::Point2d aside = cv::Point2d(-eye[1], eye[0]) / std::hypot(eye[0], eye[1]);  // across camera 1's view
  const std::vector<Walker> walkers = {{[aside](double s) { return s < 1.0 ? cv::Point2d(0, 0) : aside * 0.55; }}};
  std::vector<Targets> all;
  run(fusion, rig, walkers, alwaysSeen, 2.0, 15, 10, 0.2, &all);
  for (std::size_t k = 0; k < all.size(); ++k) EXPECT_EQ(all[k].targets.size(), 1u) << "step " << k;
}

// Camera 1 tracks someone standing at `at` for 2 s; the other cameras of a
// ring of `cameras` look at that point, clear, and see nobody: no step has
// a live target.
void expectNoTargetWhenOnlyCamera1Sees(int cameras, cv::Point2d at) {
  auto rig = ringRig(cameras);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[at](double) { return at; }}};
  for (int k = 0; k < 30; ++k) {
    const double s = k / 15.0;
    Observations obs;
    for (std::size_t c = 0; c < rig.size(); ++c)
      obs.push_back(frameOf(rig, c, walkers, s, [](std::size_t cam, std::size_t w, double t) {
        return cam == 0 ? alwaysSeen(cam, w, t) : 0;
      }));
    EXPECT_EQ(live(fusion.fuse(obs, atSeconds(s))), 0u) << s;
  }
}

TEST(FusionEvidence, OneCamerasFalseTrackIsNeverConfirmed) {
  // Camera 1 tracks someone at (1, 1) for 2 s; cameras 2 and 3 look at
  // that point, clear, and see nobody: it never becomes a target.
  expectNoTargetWhenOnlyCamera1Sees(3, {1, 1});
}

TEST(FusionEvidence, ContradictedTargetIsDeletedBeforeMaxCoast) {
  // Seen by three cameras for 1 s, then none of them, clear, sees anything
  // there: the target is gone after contradicted_max_s (0.3 s), not
  // coasting for max_coast_s (1.5 s) as a hidden one would.
  auto rig = ringRig(3);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(1, 1); }}};
  for (int k = 0; k < 40; ++k) {
    const double s = k / 15.0;
    Observations obs;
    for (std::size_t c = 0; c < rig.size(); ++c)
      obs.push_back(frameOf(rig, c, walkers, s, [](std::size_t cam, std::size_t w, double t) {
        return t < 1.0 ? alwaysSeen(cam, w, t) : 0;
      }));
    const Targets out = fusion.fuse(obs, atSeconds(s));
    if (s > 0.5 && s < 1.0) {
      EXPECT_EQ(live(out), 1u) << s;
    }
    if (s > 1.0 + 0.3 + 1.5 / 15) {
      EXPECT_TRUE(out.targets.empty()) << s;
    }
  }
}

TEST(FusionEvidence, ConfirmedTargetBehindAPillarInOneViewIsKept) {
  // Two cameras see a standing person for 1 s; then camera 2's view of
  // them is blocked by something fusion does not know of (a pillar): it
  // contradicts the target while camera 1 still sees it. One camera
  // against one is no reason to drop a confirmed target: it stays, with
  // its global id, for the 2 s the pillar hides it.
  auto rig = ringRig(2);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(0.5, 0.5); }}};
  std::uint64_t id = 0;
  for (int k = 0; k < 45; ++k) {
    const double s = k / 15.0;
    Observations obs;
    for (std::size_t c = 0; c < rig.size(); ++c)
      obs.push_back(frameOf(rig, c, walkers, s, [](std::size_t cam, std::size_t w, double t) {
        return cam == 0 || t < 1.0 ? alwaysSeen(cam, w, t) : 0;
      }));
    const Targets out = fusion.fuse(obs, atSeconds(s));
    if (s < 0.5) continue;
    const Target* t = nearest(out, walkers[0].at(s), 0.3);
    ASSERT_NE(t, nullptr) << s;
    EXPECT_EQ(live(out), 1u) << s;
    if (id == 0) id = t->global_id;
    EXPECT_EQ(t->global_id, id) << s;
  }
}

TEST(FusionEvidence, TentativeTargetOneCameraContradictsIsDropped) {
  // Camera 1 starts tracking someone camera 2, clear, does not see: one
  // view against one contradiction is not enough for a new target.
  expectNoTargetWhenOnlyCamera1Sees(2, {0.5, 0.5});
}

TEST(FusionTimeAlignment, CamerasAt15And10FpsWithADroppedFrame) {
  auto rig = ringRig(2);
  Fusion fusion = makeFusion(rig);  // sync window 50 ms
  // 1.5 m/s: without prediction to the step time, a 33 ms skew is 5 cm.
  const Walker walker{[](double s) { return cv::Point2d(-3 + 1.5 * s, 0.5); }};
  const std::vector<Walker> walkers = {walker};
  const int dropped = 20;  // camera 1's frame at 20/15 s never arrives
  int steps_without_cam1 = 0;
  int next_cam2 = 0;
  double worst = 0;
  for (int k = 0; k < 60; ++k) {  // fusion at camera 1's rate, 15 Hz
    const double s = k / 15.0;
    Observations obs;
    if (k != dropped) obs.push_back(frameOf(rig, 0, walkers, s, alwaysSeen));
    // Camera 2 at 10 fps. The step runs latency_budget (50 ms) behind the
    // newest capture, as the node does, so camera 2's frames captured up to
    // s + 50 ms have arrived.
    while (next_cam2 / 10.0 <= s + 0.05) obs.push_back(frameOf(rig, 1, walkers, next_cam2++ / 10.0, alwaysSeen));
    const Targets out = fusion.fuse(obs, atSeconds(s));
    ASSERT_EQ(out.cameras.size(), 2u);
    const CameraTiming& c1 = out.cameras[0];
    const CameraTiming& c2 = out.cameras[1];
    EXPECT_EQ(c1.camera_id, "cam1");
    if (k == dropped) {
      // Nearest camera-1 frame is 66.7 ms away: outside the window.
      EXPECT_FALSE(c1.used);
      EXPECT_NEAR(c1.lag_ms, 1000.0 / 15, 1e-3);  // newest camera-1 frame: one period old
      ++steps_without_cam1;
    } else {
      EXPECT_TRUE(c1.used);
      EXPECT_NEAR(c1.skew_ms, 0, 1e-6);
      EXPECT_NEAR(c1.lag_ms, 0, 1e-6);
    }
    // Camera 2's nearest frame is at most half its period away: 0 or
    // +-33.3 ms at 15 Hz steps over 10 fps frames.
    EXPECT_TRUE(c2.used) << s;
    EXPECT_LE(std::abs(c2.skew_ms), 1000.0 / 30 + 1e-3) << s;
    if (k >= 5) {
      const Target* t = nearest(out, walker.at(s), 0.5);
      ASSERT_NE(t, nullptr) << s;
      EXPECT_EQ(t->global_id, 1u);
      worst = std::max(worst, std::hypot(t->position.x - walker.at(s).x, t->position.y - walker.at(s).y));
      if (k == dropped) {
        EXPECT_EQ(t->cameras, std::vector<std::string>{"cam2"});
      }
    }
  }
  EXPECT_EQ(steps_without_cam1, 1);
  // Image-velocity prediction is linear in the image, exact to ~1 mm over
  // 33-67 ms at 1.5 m/s; the Kalman filter lags a little: 1 cm.
  EXPECT_LT(worst, 0.01);
}

TEST(FusionTimeAlignment, SilentCameraIsDroppedAndReported) {
  auto rig = ringRig(2);
  config::FusionConfig cfg;
  cfg.set_camera_timeout_s(0.5);
  Fusion fusion = makeFusion(rig, cfg);
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(0, 1); }}};
  Targets out;
  for (int k = 0; k < 45; ++k) {
    const double s = k / 15.0;
    Observations obs{frameOf(rig, 0, walkers, s, alwaysSeen)};
    if (s < 1.0) obs.push_back(frameOf(rig, 1, walkers, s, alwaysSeen));  // camera 2 dies at 1 s
    out = fusion.fuse(obs, atSeconds(s));
    if (s > 1.1) {
      EXPECT_FALSE(out.cameras[1].used);
      ASSERT_EQ(out.targets.size(), 1u);
      EXPECT_EQ(out.targets[0].cameras, std::vector<std::string>{"cam1"});
      EXPECT_EQ(out.targets[0].global_id, 1u);
    }
  }
  EXPECT_GT(out.cameras[1].lag_ms, 1900);  // last frame at 0.93 s, step at 2.93 s
  EXPECT_EQ(out.oldest_capture_ns, atSeconds(44 / 15.0));
}

TEST(FusionTimeAlignment, OutOfOrderLateAndUnknownFrames) {
  auto rig = ringRig(1);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(0, 0); }}};
  CameraTracks later = frameOf(rig, 0, walkers, 0.10, alwaysSeen);
  CameraTracks earlier = frameOf(rig, 0, walkers, 0.05, alwaysSeen);
  CameraTracks stranger = earlier;
  stranger.camera_id = "nobody";
  Targets out = fusion.fuse({later, earlier, stranger}, atSeconds(0.06));
  EXPECT_NEAR(out.cameras[0].skew_ms, -10, 1e-6);  // the 0.05 s frame is nearest
  EXPECT_EQ(fusion.unknownCameraFrames(), 1u);
  fusion.fuse({}, atSeconds(0.5));
  fusion.fuse({frameOf(rig, 0, walkers, 0.2, alwaysSeen)}, atSeconds(0.6));  // 0.2 < 0.5 - window
  EXPECT_EQ(fusion.lateFrames(), 1u);
}

TEST(FusionTimeAlignment, PredictTrackMovesBoxAndFoot) {
  Track2D t;
  t.box = {10, 20, 30, 40};
  t.foot = {25, 60};
  t.velocity = {100, -50};
  const Track2D p = predictTrack(t, 0.1);
  EXPECT_DOUBLE_EQ(p.foot.x, 35);
  EXPECT_DOUBLE_EQ(p.foot.y, 55);
  EXPECT_DOUBLE_EQ(p.box.x, 20);
  EXPECT_DOUBLE_EQ(p.box.y, 15);
  EXPECT_DOUBLE_EQ(p.box.width, 30);
}

TEST(FusionCreate, ErrorsAreValues) {
  EXPECT_NE(Fusion::create({}, {}).error().str().find("no calibrated cameras"), std::string::npos);
  auto rig = ringRig(2);
  std::vector<geometry::CameraModel> twice = {rig[0], rig[0]};
  EXPECT_NE(Fusion::create({}, twice).error().str().find("duplicate camera id 'cam1'"), std::string::npos);
  config::FusionConfig bad;
  bad.set_gate_ground_m(-1);
  EXPECT_NE(Fusion::create(bad, rig).error().str().find("gate_ground_m"), std::string::npos);
  config::FusionConfig zero_hits;
  zero_hits.set_confirm_hits(0);
  EXPECT_FALSE(Fusion::create(zero_hits, rig).ok());
}

TEST(FusionTracking, ConfirmMinCamerasAndTentativeTracks) {
  auto rig = ringRig(2);
  config::FusionConfig cfg;
  cfg.set_confirm_min_cameras(2);
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(1, 1); }}};
  const auto onlyFirst = [](std::size_t c, std::size_t w, double s) { return c == 0 ? alwaysSeen(c, w, s) : 0; };
  Fusion one_view = makeFusion(rig, cfg);
  std::vector<Targets> a;
  run(one_view, rig, walkers, onlyFirst, 0.5, 15, 10, 0.3, &a);
  EXPECT_EQ(a.back().targets.at(0).state, TargetState::kTentative);  // one camera never confirms it
  Fusion two_views = makeFusion(rig, cfg);
  std::vector<Targets> b;
  run(two_views, rig, walkers, alwaysSeen, 0.5, 15, 10, 0.3, &b);
  EXPECT_EQ(b.back().targets.at(0).state, TargetState::kConfirmed);

  // 2-D tracks their tracker calls tentative are not used by default.
  Fusion fusion = makeFusion(rig);
  CameraTracks f = frameOf(rig, 0, walkers, 0, alwaysSeen);
  f.tracks.at(0).state = TrackState::kTentative;
  EXPECT_TRUE(fusion.fuse({f}, atSeconds(0)).targets.empty());
  config::FusionConfig use;
  use.set_use_tentative_tracks(true);
  Fusion fusion2 = makeFusion(rig, use);
  EXPECT_EQ(fusion2.fuse({f}, atSeconds(0)).targets.size(), 1u);
}

TEST(FusionTracking, DeletedTwoDTrackIsForgotten) {
  // A 2-D track reported DELETED contributes nothing and its id may be
  // reused by the tracker for another object far away: no id theft.
  auto rig = ringRig(2);
  Fusion fusion = makeFusion(rig);
  const std::vector<Walker> walkers = {{[](double) { return cv::Point2d(2, 2); }}};
  for (int k = 0; k < 10; ++k) fusion.fuse({frameOf(rig, 0, walkers, k / 15.0, alwaysSeen)}, atSeconds(k / 15.0));
  CameraTracks f = frameOf(rig, 0, walkers, 10 / 15.0, alwaysSeen);
  f.tracks[0].state = TrackState::kDeleted;
  Targets out = fusion.fuse({f}, atSeconds(10 / 15.0));
  ASSERT_EQ(out.targets.size(), 1u);
  EXPECT_EQ(out.targets[0].state, TargetState::kCoasting);
}

}  // namespace
}  // namespace panoptes::fusion
