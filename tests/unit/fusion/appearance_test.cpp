// Fusion with the tracker's looks (panoptes/appearance/appearance.hpp):
// re-identification after every camera lost a walker, and a new camera's
// box given to the target that looks like it.
#include <set>

#include <gtest/gtest.h>

#include "panoptes/appearance/appearance.hpp"
#include "panoptes/fusion/fusion.hpp"
#include "scene.hpp"
#include "support/looks.hpp"

namespace panoptes::fusion {
namespace {

using panoptes::testing::look;
using testing::atSeconds;
using testing::observe;
using testing::ringRig;

Fusion makeFusion(std::vector<geometry::CameraModel> rig) {
  auto f = Fusion::create({}, std::move(rig));
  EXPECT_TRUE(f.ok()) << f.error().str();
  return std::move(f).value();
}

// Camera c's frame at time s: one track per (ground point, id, look).
struct Seen {
  cv::Point2d at;
  std::uint64_t id;
  Appearance look;
};
CameraTracks frame(const geometry::CameraModel& camera, double s, const std::vector<Seen>& seen) {
  CameraTracks f{camera.id(), 0, atSeconds(s), {}};
  for (const Seen& x : seen)
    if (auto t = observe(camera, x.at, x.id)) {
      t->appearance = x.look;
      f.tracks.push_back(*t);
    }
  return f;
}

std::uint64_t idNear(const Targets& out, const cv::Point2d& p) {
  for (const auto& t : out.targets)
    if ((t.state == TargetState::kConfirmed || t.state == TargetState::kCoasting) &&
        std::hypot(t.position.x - p.x, t.position.y - p.y) < 0.2)
      return t.global_id;
  return 0;
}

// A walker seen by three cameras for 1 s, then out of every view for 1.5 s
// (its target contradicted and deleted), then back 1.5 m further on with
// new 2-D track ids. Returns its global ids before and after.
std::pair<std::uint64_t, std::uint64_t> goneAndBack(const Appearance& before, const Appearance& after) {
  auto rig = ringRig(3);
  Fusion fusion = makeFusion(rig);
  std::uint64_t first = 0, second = 0;
  for (int k = 0; k < 60; ++k) {
    const double s = k / 15.0;
    const cv::Point2d at(-1.5 + 1.0 * s, 0.5);
    Observations obs;
    for (std::size_t c = 0; c < rig.size(); ++c) {
      std::vector<Seen> seen;
      if (s < 1.0) seen.push_back({at, 10 + c, before});
      if (s >= 2.5) seen.push_back({at, 20 + c, after});
      obs.push_back(frame(rig[c], s, seen));
    }
    const Targets out = fusion.fuse(obs, atSeconds(s));
    if (k == 12) first = idNear(out, at);
    if (k == 59) second = idNear(out, at);
  }
  return {first, second};
}

TEST(FusionAppearance, LostTargetIsReidentifiedByItsLook) {
  const auto [same_before, same_after] = goneAndBack(look(2, 6), look(2, 6));
  EXPECT_NE(same_before, 0u);
  EXPECT_EQ(same_after, same_before) << "the same look takes back its id";
  const auto [other_before, other_after] = goneAndBack(look(2, 6), look(5, 1));
  EXPECT_NE(other_after, 0u);
  EXPECT_NE(other_after, other_before) << "another look is another person";
  const auto [plain_before, plain_after] = goneAndBack(Appearance{}, Appearance{});
  EXPECT_NE(plain_after, 0u);
  EXPECT_NE(plain_after, plain_before) << "without appearances nothing changes";
}

TEST(FusionAppearance, LookChoosesBetweenTwoBoxesInANewCamera) {
  // Walker A (red over blue) stands at the origin, tracked by cameras 1-3.
  // Camera 4 comes on at 1 s and sees A, its box bottom 0.25 m off, and B
  // (green over grey) 0.2 m from A: by position B's box is the nearer.
  // The look gives camera 4's view of A to A's target.
  auto rig = ringRig(4);
  config::FusionConfig config;  // looks in the association (off by default)
  config.set_look_gate(0.6);
  config.set_look_cost(1.0);
  auto made = Fusion::create(config, rig);
  ASSERT_TRUE(made.ok()) << made.error().str();
  Fusion fusion = std::move(made).value();
  const cv::Point2d a(0, 0);
  const cv::Vec3d eye = rig[3].center();
  const cv::Point2d aside = cv::Point2d(-eye[1], eye[0]) / std::hypot(eye[0], eye[1]);
  const Appearance red = look(0, 5), green = look(3, 1);
  Targets out;
  for (int k = 0; k < 20; ++k) {
    const double s = k / 15.0;
    Observations obs;
    for (std::size_t c = 0; c < 3; ++c) obs.push_back(frame(rig[c], s, {{a, 10 + c, red}}));
    if (s >= 1.0) obs.push_back(frame(rig[3], s, {{a - aside * 0.25, 40, red}, {a + aside * 0.2, 41, green}}));
    out = fusion.fuse(obs, atSeconds(s));
    if (s < 1.0) continue;
    const Target* target = nullptr;
    for (const auto& t : out.targets)
      if (std::hypot(t.position.x - a.x, t.position.y - a.y) < 0.2 && t.tracks.size() >= 3) target = &t;
    ASSERT_NE(target, nullptr) << s;
    std::set<std::uint64_t> ids;
    for (const auto& r : target->tracks)
      if (r.camera_id == "cam4") ids.insert(r.track_id);
    EXPECT_EQ(ids, std::set<std::uint64_t>{40}) << s;
  }
}

}  // namespace
}  // namespace panoptes::fusion
