#include "panoptes/geometry/camera_model.hpp"

#include <filesystem>
#include <fstream>

#include <cmath>

#include <gtest/gtest.h>


namespace panoptes::geometry {
namespace {

namespace fs = std::filesystem;

class CalibFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("panoptes_calib_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  fs::path dir_;
};

constexpr const char* kGoodYaml = R"(%YAML:1.0
---
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 640., 0., 810., 360., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.2, 0.05, 0., 0., 0. ]
)";

config::Calibration withPose(config::Calibration c) {
  auto* ex = c.mutable_extrinsics();
  for (double v : {0.0, 0.0, 0.0}) ex->add_rvec(v);
  for (double v : {0.0, 0.0, 5.0}) ex->add_tvec(v);
  return c;
}

TEST_F(CalibFile, ReadsOpenCvYaml) {
  const auto in = readOpenCvIntrinsics(write("cam.yml", kGoodYaml));
  ASSERT_TRUE(in.ok()) << in.error().str();
  EXPECT_EQ(in->fx(), 800);
  EXPECT_EQ(in->fy(), 810);
  EXPECT_EQ(in->cx(), 640);
  EXPECT_EQ(in->width(), 1280u);
  EXPECT_EQ(in->height(), 720u);
  ASSERT_EQ(in->distortion_size(), 5);
  EXPECT_EQ(in->distortion(0), -0.2);
}

TEST_F(CalibFile, YamlRoundTrip) {
  config::Intrinsics in;
  in.set_fx(500);
  in.set_fy(501);
  in.set_cx(320);
  in.set_cy(240);
  in.set_width(640);
  in.set_height(480);
  for (double d : {0.1, -0.01, 0.0, 0.0}) in.add_distortion(d);
  ASSERT_TRUE(writeOpenCvIntrinsics(dir_ / "out.yml", in).ok());
  const auto back = readOpenCvIntrinsics(dir_ / "out.yml");
  ASSERT_TRUE(back.ok()) << back.error().str();
  EXPECT_EQ(back->SerializeAsString(), in.SerializeAsString());
}

TEST_F(CalibFile, CalibrationFromYamlRelativeToSiteFolder) {
  write("cam.yml", kGoodYaml);
  config::Calibration c;
  c.set_opencv_yaml("cam.yml");
  const auto cam = CameraModel::fromCalibration("cam1", withPose(c), dir_);
  ASSERT_TRUE(cam.ok()) << cam.error().str();
  EXPECT_EQ(cam->K()(1, 1), 810);
  EXPECT_EQ(cam->distortion().size(), 5u);
  EXPECT_EQ(cam->imageSize(), cv::Size(1280, 720));
}

TEST_F(CalibFile, MissingKeyNamesFileAndKey) {
  const auto p = write("nokey.yml", "%YAML:1.0\n---\nimage_width: 640\n");
  const auto in = readOpenCvIntrinsics(p);
  ASSERT_FALSE(in.ok());
  EXPECT_NE(in.error().str().find(p.string()), std::string::npos) << in.error().str();
  EXPECT_NE(in.error().str().find("missing key 'camera_matrix'"), std::string::npos) << in.error().str();

  const auto p2 = write("nodist.yml",
                        "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                        "   data: [ 800., 0., 640., 0., 800., 360., 0., 0., 1. ]\n");
  const auto in2 = readOpenCvIntrinsics(p2);
  ASSERT_FALSE(in2.ok());
  EXPECT_NE(in2.error().str().find("missing key 'distortion_coefficients'"), std::string::npos) << in2.error().str();
}

TEST_F(CalibFile, WrongMatrixShape) {
  const auto p = write("shape.yml",
                       "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 3\n   dt: d\n"
                       "   data: [ 800., 0., 640., 0., 800., 360. ]\n"
                       "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n"
                       "   data: [ 0., 0., 0., 0. ]\n");
  const auto in = readOpenCvIntrinsics(p);
  ASSERT_FALSE(in.ok());
  EXPECT_NE(in.error().str().find("'camera_matrix' must be 3x3, got 2x3"), std::string::npos) << in.error().str();

  const auto p2 = write("dist.yml",
                        "%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                        "   data: [ 800., 0., 640., 0., 800., 360., 0., 0., 1. ]\n"
                        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n"
                        "   data: [ 0., 0., 0. ]\n");
  const auto in2 = readOpenCvIntrinsics(p2);
  ASSERT_FALSE(in2.ok());
  EXPECT_NE(in2.error().str().find("4, 5, 8 or 12 values, got 3"), std::string::npos) << in2.error().str();
}

TEST_F(CalibFile, NotYamlAtAllNamesTheFile) {
  const auto p = write("junk.yml", "this: [is not: closed\n");
  const auto in = readOpenCvIntrinsics(p);
  ASSERT_FALSE(in.ok());
  EXPECT_NE(in.error().str().find(p.string()), std::string::npos) << in.error().str();
  EXPECT_FALSE(readOpenCvIntrinsics(dir_ / "absent.yml").ok());
}

config::Calibration goodIntrinsics() {
  config::Calibration c;
  auto* in = c.mutable_intrinsics();
  in->set_fx(800);
  in->set_fy(800);
  in->set_cx(640);
  in->set_cy(360);
  return c;
}

TEST(CalibConfig, NonOrthonormalRotationIsRefused) {
  auto c = goodIntrinsics();
  auto* ex = c.mutable_extrinsics();
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.1, 1.0}) ex->add_rotation(v);
  for (double v : {0.0, 0.0, 5.0}) ex->add_tvec(v);
  const auto cam = CameraModel::fromCalibration("cam7", c);
  ASSERT_FALSE(cam.ok());
  EXPECT_NE(cam.error().str().find("cam7"), std::string::npos) << cam.error().str();
  EXPECT_NE(cam.error().str().find("not orthonormal"), std::string::npos) << cam.error().str();
}

TEST(CalibConfig, ReflectionIsRefused) {
  auto c = goodIntrinsics();
  auto* ex = c.mutable_extrinsics();
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0}) ex->add_rotation(v);
  for (double v : {0.0, 0.0, 5.0}) ex->add_tvec(v);
  const auto cam = CameraModel::fromCalibration("cam1", c);
  ASSERT_FALSE(cam.ok());
  EXPECT_NE(cam.error().str().find("determinant -1"), std::string::npos) << cam.error().str();
}

TEST(CalibConfig, RotationFieldsAndCounts) {
  auto both = goodIntrinsics();
  for (double v : {0.0, 0.0, 0.0}) both.mutable_extrinsics()->add_rvec(v);
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) both.mutable_extrinsics()->add_rotation(v);
  for (double v : {0.0, 0.0, 5.0}) both.mutable_extrinsics()->add_tvec(v);
  EXPECT_NE(CameraModel::fromCalibration("c", both).error().str().find("exactly one of rvec"), std::string::npos);

  auto short_t = goodIntrinsics();
  for (double v : {0.0, 0.0, 0.0}) short_t.mutable_extrinsics()->add_rvec(v);
  short_t.mutable_extrinsics()->add_tvec(1);
  EXPECT_NE(CameraModel::fromCalibration("c", short_t).error().str().find("tvec: expected 3 values, got 1"),
            std::string::npos);

  EXPECT_NE(CameraModel::fromCalibration("c", goodIntrinsics()).error().str().find("no extrinsics"), std::string::npos);

  auto no_fx = withPose(goodIntrinsics());
  no_fx.mutable_intrinsics()->clear_fx();
  EXPECT_NE(CameraModel::fromCalibration("c", no_fx).error().str().find("fx, fy, cx and cy are required"),
            std::string::npos);

  auto bad_dist = withPose(goodIntrinsics());
  bad_dist.mutable_intrinsics()->add_distortion(0.1);
  EXPECT_NE(CameraModel::fromCalibration("c", bad_dist).error().str().find("got 1"), std::string::npos);
}

TEST(CalibCameraModel, ConfigRoundTripAndProjection) {
  // 12 m from the origin, 5 m high, looking at it; 1280x720, strong distortion.
  const auto made = cameraLookingAt("cam1", {800, 0, 640, 0, 800, 360, 0, 0, 1}, {-0.25, 0.07, 0.001, 0.002, -0.01},
                                    {12 * std::cos(0.3), 12 * std::sin(0.3), 5}, {0, 0, 0}, {1280, 720});
  ASSERT_TRUE(made.ok()) << made.error().str();
  const CameraModel& cam = *made;
  const auto back = CameraModel::fromCalibration("again", cam.toCalibration());
  ASSERT_TRUE(back.ok()) << back.error().str();
  // Rodrigues round trip: 1e-12 relative, so 1e-9 on 12 m translations.
  EXPECT_LT(cv::norm(back->R() - cam.R(), cv::NORM_INF), 1e-9);
  EXPECT_LT(cv::norm(back->t() - cam.t()), 1e-9);
  // undistort(distort(n)) == n over the whole image: 1e-9 in normalized
  // units is 1e-6 px, the accuracy the fusion core needs for exact tests.
  for (double u = 0; u <= 1280; u += 160)
    for (double v = 0; v <= 720; v += 90) {
      const cv::Point2d n = cam.undistort({u, v});
      const cv::Point2d px = cam.distort(n);
      EXPECT_LT(cv::norm(px - cv::Point2d(u, v)), 1e-6) << u << "," << v;
    }
  // The camera centre projects nowhere; a ray through a pixel meets the point.
  const cv::Point3d X(1, -2, 0.5);
  const auto px = cam.project(X);
  ASSERT_TRUE(px.has_value());
  const Ray r = cam.ray(*px);
  const cv::Vec3d to = cv::Vec3d(X.x, X.y, X.z) - r.origin;
  EXPECT_LT(cv::norm(to - r.direction * to.dot(r.direction)), 1e-6);
}

}  // namespace
}  // namespace panoptes::geometry
