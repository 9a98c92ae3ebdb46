// The synthetic world: calibration, ground-truth boxes, visibility,
// determinism, expected events, the dataset writer.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/sim/dataset.hpp"
#include "panoptes/sim/world.hpp"

namespace fs = std::filesystem;
using panoptes::config::Scenario;
using panoptes::sim::World;

namespace {

World makeWorld(const Scenario& s) {
  std::string error;
  auto w = World::create(s, &error);
  if (!w) throw std::runtime_error("World::create: " + error);
  return std::move(*w);
}

Scenario parse(const std::string& text) {
  Scenario s;
  if (!google::protobuf::TextFormat::ParseFromString(text, &s)) throw std::runtime_error("bad scenario text");
  return s;
}

// One camera 1 m high at y = -6 looking along +y (horizontally), no
// distortion, and the walkers given.
Scenario lineOfSight(const std::string& walkers, const std::string& extra = "") {
  return parse(R"(
    name: "line_of_sight" seed: 7 duration_s: 1 fps: 10
    site { area_min_x: -5 area_min_y: -5 area_max_x: 5 area_max_y: 8 cameras { id: "c" } }
    camera_poses { camera: "c" position { x: 0 y: -6 z: 1.0 } look_at { x: 0 y: 0 z: 1.0 } hfov_deg: 60 }
  )" + walkers + extra);
}

std::string standing(int id, double x, double y, double h = 1.75, double w = 0.5) {
  std::ostringstream o;
  o << "walkers { id: " << id << " height_m: " << h << " width_m: " << w << " waypoints { x: " << x << " y: " << y
    << " } waypoints { x: " << x << " y: " << y + 0.001 << " speed_mps: 0.0001 } }\n";
  return o.str();
}

// Pixels of walker index `owner` (1-based) in `with`'s frame 0, over those
// of walker `owner_alone` in `alone` (the same walker unoccluded).
double pixelFraction(const World& with, std::uint16_t owner, const World& alone, std::uint16_t owner_alone) {
  cv::Mat ids_with, ids_alone;
  with.renderIds(0, 0, ids_with);
  alone.renderIds(0, 0, ids_alone);
  return static_cast<double>(cv::countNonZero(ids_with == owner)) / cv::countNonZero(ids_alone == owner_alone);
}

fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("panoptes_sim_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// Box around the walker's 3-D extent projected with OpenCV's projectPoints
// and the calibration written into the site (independent of World's own
// projection code).
cv::Rect2d projectedBox(const panoptes::config::Camera& cam, const panoptes::sim::WalkerState& w) {
  const auto& in = cam.calibration().intrinsics();
  const auto& ex = cam.calibration().extrinsics();
  const cv::Matx33d k(in.fx(), 0, in.cx(), 0, in.fy(), in.cy(), 0, 0, 1);
  std::vector<double> dist(in.distortion().begin(), in.distortion().end());
  const cv::Vec3d rvec(ex.rvec(0), ex.rvec(1), ex.rvec(2)), tvec(ex.tvec(0), ex.tvec(1), ex.tvec(2));
  const auto sh = panoptes::sim::walkerShape(w.height_m, w.width_m);
  std::vector<cv::Point3d> pts;
  const int n = 360;  // one sample per degree: sub-pixel silhouette error
  for (int i = 0; i < n; ++i) {
    const double a = 2 * CV_PI * i / n, c = std::cos(a), s = std::sin(a);
    for (double z : {0.0, 0.5 * sh.leg_top, sh.leg_top})
      pts.emplace_back(w.position.x + sh.leg_r * c, w.position.y + sh.leg_r * s, z);
    for (double z : {sh.torso_bottom, 0.5 * (sh.torso_bottom + sh.torso_top), sh.torso_top})
      pts.emplace_back(w.position.x + sh.torso_r * c, w.position.y + sh.torso_r * s, z);
    for (int lat = -30; lat <= 30; lat += 3) {
      const double b = lat * CV_PI / 60.0;
      pts.emplace_back(w.position.x + sh.head_r * std::cos(b) * c, w.position.y + sh.head_r * std::cos(b) * s,
                       sh.head_z + sh.head_r * std::sin(b));
    }
  }
  std::vector<cv::Point2d> img;
  cv::projectPoints(pts, rvec, tvec, k, dist, img);
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const auto& p : img) {
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y);
    y1 = std::max(y1, p.y);
  }
  return {x0, y0, x1 - x0, y1 - y0};
}

}  // namespace

TEST(SimWorld, StandardScenarioBuildsWithEveryBehaviour) {
  const World w = makeWorld(panoptes::sim::standardScenario());
  EXPECT_EQ(w.cameras().size(), 4u);
  EXPECT_EQ(w.frameCount(), 900);
  EXPECT_DOUBLE_EQ(w.fps(), 15.0);
  for (const auto& c : w.cameras()) {
    EXPECT_EQ(c.imageSize(), cv::Size(640, 480));
  }
  std::set<std::string> kinds, rules;
  for (const auto& e : w.expectedEvents()) {
    kinds.insert(e.kind);
    if (!e.rule_id.empty()) rules.insert(e.rule_id);
  }
  EXPECT_EQ(kinds, (std::set<std::string>{"zone_enter", "zone_exit", "tripwire", "loitering", "running"}));
  EXPECT_EQ(rules, (std::set<std::string>{"r_restricted", "r_gate", "r_loiter", "r_speed"}));
}

TEST(SimWorld, EmbeddedStandardScenarioIsTheFileInTheRepo) {
  std::ifstream in(PANOPTES_STANDARD_SCENARIO);
  ASSERT_TRUE(in) << PANOPTES_STANDARD_SCENARIO;
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(parse(text.str()),
                                                                 panoptes::sim::standardScenario()));
}

TEST(SimWorld, StandardCalibrationMatchesThePoses) {
  // The file carries the calibration too (so it is a complete site); it must
  // be exactly what the simulator derives from camera_poses.
  const Scenario file = panoptes::sim::standardScenario();
  const World w = makeWorld(file);
  ASSERT_EQ(file.site().cameras_size(), w.site().cameras_size());
  for (int i = 0; i < file.site().cameras_size(); ++i)
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(file.site().cameras(i).calibration(),
                                                                   w.site().cameras(i).calibration()))
        << file.site().cameras(i).id() << ":\n" << file.site().cameras(i).calibration().DebugString() << "vs\n"
        << w.site().cameras(i).calibration().DebugString();
}

TEST(SimWorld, CalibrationInTheSiteReproducesTheCameras) {
  const World w = makeWorld(panoptes::sim::standardScenario());
  // A scenario whose cameras come only from the site's calibration.
  Scenario again = w.scenario();
  again.clear_camera_poses();
  const World w2 = makeWorld(again);
  ASSERT_EQ(w2.cameras().size(), w.cameras().size());
  for (std::size_t c = 0; c < w.cameras().size(); ++c) {
    for (const cv::Point3d p : {cv::Point3d(1, 1, 0), cv::Point3d(6, 4, 1.7), cv::Point3d(11, 7, 0.5)}) {
      const cv::Point2d a = *w.cameras()[c].project(p), b = *w2.cameras()[c].project(p);
      EXPECT_NEAR(a.x, b.x, 1e-6);  // the text round trip keeps doubles exactly; 1e-6 px is far below any use
      EXPECT_NEAR(a.y, b.y, 1e-6);
    }
  }
  cv::Mat f1, f2;
  w.render(2, 300, f1);
  w2.render(2, 300, f2);
  EXPECT_EQ(cv::norm(f1, f2, cv::NORM_INF), 0.0);
}

TEST(SimWorld, GroundTruthBoxesAreTheProjectedWalkersAndWhatIsDrawn) {
  const World w = makeWorld(panoptes::sim::standardScenario());
  const auto& site = w.site();
  int compared = 0, compared_drawn = 0;
  cv::Mat ids;
  for (int f = 0; f < w.frameCount(); f += 15) {
    const auto gt = w.groundTruth(f);
    for (std::size_t c = 0; c < w.cameras().size(); ++c) {
      w.renderIds(c, f, ids);
      for (const auto& b : gt.boxes[c]) {
        if (b.visibility < 0.5) continue;
        const auto& ws = gt.walkers[b.walker_id - 1];  // ids are 1..8 in walker order
        ASSERT_EQ(ws.id, b.walker_id);
        const cv::Rect2d p = projectedBox(site.cameras(static_cast<int>(c)), ws);
        // Only boxes not clipped by the image edge compare with the projection.
        if (p.x < 0 || p.y < 0 || p.x + p.width > 639 || p.y + p.height > 479) continue;
        // 1 px: the issue's tolerance; sampling error of both sides is < 0.2 px.
        EXPECT_NEAR(b.x, p.x, 1.0) << "cam " << c << " frame " << f << " walker " << b.walker_id;
        EXPECT_NEAR(b.y, p.y, 1.0);
        EXPECT_NEAR(b.x + b.w, p.x + p.width, 1.0);
        EXPECT_NEAR(b.y + b.h, p.y + p.height, 1.0);
        ++compared;
        if (b.visibility < 0.999) continue;
        // Fully visible: the drawn pixels fill the box to within 1 px. A drawn
        // pixel centred on integer u covers [u - 0.5, u + 0.5] (OpenCV's
        // convention, as the box's), so the drawn extent is the bounding
        // rectangle grown by half a pixel on each side.
        cv::Mat mask = ids == static_cast<std::uint16_t>(b.walker_id);
        const cv::Rect drawn = cv::boundingRect(mask);
        EXPECT_NEAR(drawn.x - 0.5, b.x, 1.0);
        EXPECT_NEAR(drawn.y - 0.5, b.y, 1.0);
        EXPECT_NEAR(drawn.x + drawn.width - 0.5, b.x + b.w, 1.0);
        EXPECT_NEAR(drawn.y + drawn.height - 0.5, b.y + b.h, 1.0);
        ++compared_drawn;
      }
    }
  }
  EXPECT_GT(compared, 100);      // the standard scenario has hundreds of visible boxes
  EXPECT_GT(compared_drawn, 50);
}

TEST(SimWorld, WalkerExactlyBehindAnotherIsHidden) {
  // Same size, B 2 m behind A on the camera's line of sight: B is smaller in
  // the image and entirely inside A.
  const World w = makeWorld(lineOfSight(standing(1, 0, 0) + standing(2, 0, 2)));
  const auto gt = w.groundTruth(0);
  ASSERT_EQ(gt.boxes[0].size(), 2u);
  EXPECT_EQ(gt.boxes[0][0].walker_id, 1u);
  EXPECT_DOUBLE_EQ(gt.boxes[0][0].visibility, 1.0);
  EXPECT_EQ(gt.boxes[0][1].walker_id, 2u);
  EXPECT_DOUBLE_EQ(gt.boxes[0][1].visibility, 0.0);
}

TEST(SimWorld, PartialOcclusionVisibilityIsTheVisiblePixelFraction) {
  // B half a body width to the side of A's line of sight.
  const World both = makeWorld(lineOfSight(standing(1, 0, 0) + standing(2, 0.3, 2)));
  const World alone = makeWorld(lineOfSight(standing(2, 0.3, 2)));
  const double expected = pixelFraction(both, 2, alone, 1);
  EXPECT_GT(expected, 0.2);
  EXPECT_LT(expected, 0.8);
  const auto gt = both.groundTruth(0);
  ASSERT_EQ(gt.boxes[0].size(), 2u);
  EXPECT_NEAR(gt.boxes[0][1].visibility, expected, 1e-9);  // same pixels counted: exact
  EXPECT_DOUBLE_EQ(gt.boxes[0][0].visibility, 1.0);
}

TEST(SimWorld, ClutterHidesTheWalkerBehindIt) {
  // A 0.9 m wall between the camera and the walker hides the lower body.
  const std::string wall =
      "clutter { id: \"wall\" x: 0 y: -1 size_x: 3 size_y: 0.2 height: 0.9 }\n";
  const World w = makeWorld(lineOfSight(standing(1, 0, 0), wall));
  const World open = makeWorld(lineOfSight(standing(1, 0, 0)));
  const double expected = pixelFraction(w, 1, open, 1);
  EXPECT_GT(expected, 0.3);
  EXPECT_LT(expected, 0.7);
  const auto gt = w.groundTruth(0);
  ASSERT_EQ(gt.boxes[0].size(), 1u);
  EXPECT_NEAR(gt.boxes[0][0].visibility, expected, 1e-9);
  // The box is the walker's full extent, not the visible part.
  const auto gt_open = open.groundTruth(0);
  EXPECT_DOUBLE_EQ(gt.boxes[0][0].h, gt_open.boxes[0][0].h);
}

TEST(SimWorld, SameSeedGivesIdenticalFramesAndAnotherSeedDoesNot) {
  Scenario s = panoptes::sim::standardScenario();
  s.set_duration_s(4);
  const World a = makeWorld(s);
  const World b = makeWorld(s);
  s.set_seed(s.seed() + 1);
  const World c = makeWorld(s);
  cv::Mat fa, fb, fc;
  for (int f : {0, 17, 59}) {
    for (std::size_t cam = 0; cam < a.cameras().size(); ++cam) {
      a.render(cam, f, fa);
      b.render(cam, f, fb);
      c.render(cam, f, fc);
      ASSERT_EQ(fa.total() * fa.elemSize(), fb.total() * fb.elemSize());
      EXPECT_EQ(std::memcmp(fa.data, fb.data, fa.total() * fa.elemSize()), 0) << "cam " << cam << " frame " << f;
      EXPECT_GT(cv::norm(fa, fc, cv::NORM_L1), 0.0);
    }
  }
}

TEST(SimWorld, ExpectedEventsOfAScriptedWalk) {
  // A walker at 1 m/s along y = 1 from x = -2 to x = 8: enters the zone
  // [2,4]x[0,2] at x = 2 (t = 4 s), leaves at x = 4 (t = 6 s), crosses the
  // tripwire x = 6 (a = (6,0) -> b = (6,2)) left to right at t = 8 s; a
  // second one runs at 4 m/s; a third cuts the zone's corner, in for less
  // than the rule's debounce (0.5 s), so no alarm is expected of it.
  const Scenario s = parse(R"(
    name: "scripted" duration_s: 12 fps: 10
    site {
      area_min_x: -3 area_min_y: -3 area_max_x: 10 area_max_y: 5
      cameras { id: "c" }
      zones { id: "z" points { x: 2 y: 0 } points { x: 4 y: 0 } points { x: 4 y: 2 } points { x: 2 y: 2 } }
      tripwires { id: "t" a { x: 6 y: 0 } b { x: 6 y: 2 } }
      rules { id: "in" kind: RULE_ZONE_INTRUSION zone: "z" }
      rules { id: "cross" kind: RULE_TRIPWIRE tripwire: "t" direction: A_TO_B }
      rules { id: "fast" kind: RULE_SPEED speed_mps: 3 }
    }
    camera_poses { camera: "c" position { x: 3 y: -6 z: 4 } look_at { x: 3 y: 1 z: 0 } }
    walkers { id: 1 waypoints { x: -2 y: 1 } waypoints { x: 8 y: 1 speed_mps: 1 } }
    walkers { id: 2 start_s: 1 waypoints { x: 9 y: 4 } waypoints { x: -2 y: 4 speed_mps: 4 } }
    walkers { id: 3 waypoints { x: 2.3 y: -1 } waypoints { x: 2.6 y: 0.1 speed_mps: 1 }
              waypoints { x: 2.9 y: -1 speed_mps: 1 } }
  )");
  const World w = makeWorld(s);
  const auto ev = w.expectedEvents();
  auto find = [&](const std::string& kind, std::uint32_t id) -> const panoptes::sim::ExpectedEvent* {
    for (const auto& e : ev)
      if (e.kind == kind && e.walker_id == id) return &e;
    return nullptr;
  };
  const auto* enter = find("zone_enter", 1);
  const auto* exit = find("zone_exit", 1);
  const auto* cross = find("tripwire", 1);
  const auto* run = find("running", 2);
  ASSERT_TRUE(enter && exit && cross && run);
  // One frame (0.1 s): events are reported on the first frame past the edge.
  EXPECT_NEAR(enter->time_s, 4.0, 0.1 + 1e-9);
  EXPECT_EQ(enter->rule_id, "in");
  EXPECT_EQ(enter->where, "z");
  // Out once 0.1 m beyond the edge (the rule's hysteresis), as the rule says.
  EXPECT_NEAR(exit->time_s, 6.1, 0.1 + 1e-9);
  EXPECT_NEAR(cross->time_s, 8.0, 0.1 + 1e-9);
  EXPECT_EQ(cross->direction, "a_to_b");
  EXPECT_EQ(cross->rule_id, "cross");
  EXPECT_NEAR(run->time_s, 1.0, 0.1 + 1e-9);
  EXPECT_EQ(run->rule_id, "fast");
  EXPECT_EQ(find("running", 1), nullptr);
  EXPECT_EQ(find("zone_enter", 2), nullptr);
  const auto* corner_in = find("zone_enter", 3);
  const auto* corner_out = find("zone_exit", 3);
  ASSERT_TRUE(corner_in && corner_out) << "walker 3 must enter and leave the zone";
  EXPECT_LT(corner_out->time_s - corner_in->time_s, 0.5);
  EXPECT_EQ(corner_in->rule_id, "") << "a stay shorter than the debounce raises nothing";
  EXPECT_EQ(corner_out->rule_id, "");
  EXPECT_EQ(ev.size(), 6u);
}

TEST(SimWorld, BadScenarioIsAnErrorValue) {
  std::string error;
  Scenario s = lineOfSight(standing(1, 0, 0));
  s.mutable_walkers(0)->clear_waypoints();
  EXPECT_FALSE(World::create(s, &error));
  EXPECT_NE(error.find("walkers[id 1]"), std::string::npos) << error;
  s = lineOfSight(standing(1, 0, 0));
  s.mutable_camera_poses(0)->set_camera("nope");
  EXPECT_FALSE(World::create(s, &error));
  EXPECT_NE(error.find("nope"), std::string::npos) << error;
}

TEST(SimWorld, OutageIntervalIsPerCamera) {
  const World w = makeWorld(panoptes::sim::standardScenario());
  const auto cam4 = w.cameraIndex("cam4");
  ASSERT_TRUE(cam4);
  EXPECT_FALSE(w.inOutage(*cam4, 44 * 15 - 1));
  EXPECT_TRUE(w.inOutage(*cam4, 44 * 15));
  EXPECT_TRUE(w.inOutage(*cam4, 48 * 15 - 1));
  EXPECT_FALSE(w.inOutage(*cam4, 48 * 15));
  EXPECT_FALSE(w.inOutage(0, 44 * 15));
}

TEST(SimDataset, WritesEveryFileAndGroundTruthParses) {
  Scenario s = panoptes::sim::standardScenario();
  s.set_duration_s(2);
  const World w = makeWorld(s);
  const fs::path dir = tempDir("dataset");
  panoptes::sim::DatasetWriter writer(w, dir, "avi");
  std::string error;
  ASSERT_TRUE(writer.open(&error)) << error;
  for (int f = 0; f < w.frameCount(); ++f) ASSERT_TRUE(writer.writeFrame(f, &error)) << error;
  ASSERT_TRUE(writer.finish(&error)) << error;

  for (const char* name : {"site.pbtxt", "world.csv", "events.jsonl"}) EXPECT_TRUE(fs::exists(dir / name)) << name;
  panoptes::config::Site site;
  {
    std::ifstream in(dir / "site.pbtxt");
    std::stringstream text;
    text << in.rdbuf();
    ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(text.str(), &site));
  }
  ASSERT_EQ(site.cameras_size(), 4);
  for (const auto& cam : site.cameras()) {
    EXPECT_TRUE(cam.has_file());
    EXPECT_EQ(cam.calibration().extrinsics().rvec_size(), 3);
    const fs::path cdir = dir / cam.id();
    EXPECT_TRUE(fs::exists(cdir / "seqinfo.ini"));
    cv::VideoCapture video((dir / cam.file().path()).string());
    ASSERT_TRUE(video.isOpened()) << cam.file().path();
    int frames = 0;
    cv::Mat m;
    while (video.read(m)) ++frames;
    EXPECT_EQ(frames, w.frameCount());
    std::ifstream gt(cdir / "gt" / "gt.txt");
    ASSERT_TRUE(gt);
    std::string line;
    int rows = 0;
    while (std::getline(gt, line)) {
      std::vector<double> v;
      std::stringstream ls(line);
      std::string field;
      while (std::getline(ls, field, ',')) v.push_back(std::stod(field));
      ASSERT_EQ(v.size(), 9u) << line;
      EXPECT_GE(v[0], 1);
      EXPECT_LE(v[0], w.frameCount());
      EXPECT_GE(v[1], 1);
      EXPECT_LE(v[1], 8);
      EXPECT_GT(v[4], 0);
      EXPECT_GT(v[5], 0);
      EXPECT_EQ(v[6], 1);
      EXPECT_EQ(v[7], 1);
      EXPECT_GE(v[8], 0);
      EXPECT_LE(v[8], 1);
      ++rows;
    }
    // Walker 1 is in the scene from t = 1 s; each camera sees it at some point.
    EXPECT_GT(rows, 0) << cam.id();
  }
  std::ifstream csv(dir / "world.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "frame,time_s,walker_id,x,y,z,vx,vy,present");
  fs::remove_all(dir);
}

TEST(SimDataset, UnwritableFolderIsAnError) {
  Scenario s = panoptes::sim::standardScenario();
  s.set_duration_s(0.2);
  const World w = makeWorld(s);
  const fs::path dir = tempDir("unwritable");
  std::ofstream(dir / "file") << "x";
  panoptes::sim::DatasetWriter writer(w, dir / "file" / "sub", "avi");
  std::string error;
  EXPECT_FALSE(writer.open(&error));
  EXPECT_NE(error.find((dir / "file" / "sub").string()), std::string::npos) << error;
  fs::remove_all(dir);
}
