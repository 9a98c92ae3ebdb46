#include "panoptes/geometry/chessboard.hpp"

#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "panoptes/geometry/camera_model.hpp"

namespace panoptes::geometry {
namespace {

namespace fs = std::filesystem;

// The camera the images are rendered with.
const cv::Size kImage(640, 480);
const cv::Matx33d kK(560, 0, 318, 0, 565, 243, 0, 0, 1);
const std::vector<double> kDistortion = {-0.15, 0.05, 0, 0, 0};
constexpr int kSuper = 3;  // samples per pixel side (anti-aliasing)

// Renders a chessboard seen from a camera by inverse mapping: every
// (sub)pixel is undistorted to its normalized ray (cv::undistortPoints),
// the ray meets the board plane through the inverse of the board-to-image
// homography [r1 r2 t], and the square it lands on gives its colour. Samples
// are averaged per pixel, so edges are anti-aliased as a real lens would.
class ChessboardRenderer {
 public:
  ChessboardRenderer(const cv::Matx33d& K, const std::vector<double>& D, const Chessboard& board)
      : board_(board) {
    std::vector<cv::Point2d> pixels;
    for (int y = 0; y < kImage.height * kSuper; ++y)
      for (int x = 0; x < kImage.width * kSuper; ++x)
        pixels.emplace_back((x + 0.5) / kSuper - 0.5, (y + 0.5) / kSuper - 0.5);
    cv::undistortPoints(pixels, normalized_, K, D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 1e-10));
  }

  // Board frame: inner corner (c, r) at (c * s, r * s, 0); X_cam = R X + t.
  cv::Mat render(const cv::Matx33d& R, const cv::Vec3d& t) const {
    const cv::Matx33d H(R(0, 0), R(0, 1), t[0], R(1, 0), R(1, 1), t[1], R(2, 0), R(2, 1), t[2]);
    const cv::Matx33d Hinv = H.inv();
    const double s = board_.square_m;
    const int cols = board_.inner_corners.width, rows = board_.inner_corners.height;
    cv::Mat image(kImage, CV_8U);
    for (int y = 0; y < kImage.height; ++y)
      for (int x = 0; x < kImage.width; ++x) {
        int sum = 0;
        for (int sy = 0; sy < kSuper; ++sy)
          for (int sx = 0; sx < kSuper; ++sx) {
            const cv::Point2d& n =
                normalized_[static_cast<std::size_t>((y * kSuper + sy) * kImage.width * kSuper + x * kSuper + sx)];
            const cv::Vec3d b = Hinv * cv::Vec3d(n.x, n.y, 1);
            const double bx = b[0] / b[2] / s, by = b[1] / b[2] / s;
            int value = 90;  // background
            if (bx >= -2 && bx <= cols + 1 && by >= -2 && by <= rows + 1) {
              value = 235;  // white margin of one square
              if (bx >= -1 && bx < cols && by >= -1 && by < rows)
                value = ((static_cast<int>(std::floor(bx)) + static_cast<int>(std::floor(by))) % 2 == 0) ? 20 : 235;
            }
            sum += value;
          }
        image.at<unsigned char>(y, x) = static_cast<unsigned char>(sum / (kSuper * kSuper));
      }
    return image;
  }

 private:
  Chessboard board_;
  std::vector<cv::Point2d> normalized_;
};

struct Pose {
  cv::Matx33d R;
  cv::Vec3d t;
};

// The board with its white margin is at least 10 px inside the image
// (corners of the margin, pinhole projection: distortion only pulls inwards).
bool inView(const Pose& p, const Chessboard& board) {
  const double s = board.square_m;
  for (double bx : {-2.0, board.inner_corners.width + 1.0})
    for (double by : {-2.0, board.inner_corners.height + 1.0}) {
      const cv::Vec3d c = p.R * cv::Vec3d(bx * s, by * s, 0) + p.t;
      const double u = kK(0, 0) * c[0] / c[2] + kK(0, 2), v = kK(1, 1) * c[1] / c[2] + kK(1, 2);
      if (!(c[2] > 0 && u > 10 && v > 10 && u < kImage.width - 10 && v < kImage.height - 10)) return false;
    }
  return true;
}

// Board poses 0.4-0.6 m in front of the camera, tilted up to ~35 degrees,
// fully inside the image.
std::vector<Pose> boardPoses(int count, const Chessboard& board, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> tilt(-0.6, 0.6), roll(-0.3, 0.3), depth(0.4, 0.6), shift(-0.04, 0.04);
  const double s = board.square_m;
  const cv::Vec3d centre(s * (board.inner_corners.width - 1) / 2, s * (board.inner_corners.height - 1) / 2, 0);
  std::vector<Pose> poses;
  for (int attempt = 0; attempt < 1000 && static_cast<int>(poses.size()) < count; ++attempt) {
    cv::Matx33d R;
    cv::Rodrigues(cv::Vec3d(tilt(rng), tilt(rng), roll(rng)), R);
    const cv::Vec3d t = cv::Vec3d(shift(rng), shift(rng), depth(rng)) - R * centre;
    if (inView({R, t}, board)) poses.push_back({R, t});
  }
  return poses;
}

class CalibChessboard : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("panoptes_board_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<fs::path> renderSet(const std::vector<Pose>& poses, const std::string& prefix,
                                  const ChessboardRenderer& renderer) {
    std::vector<fs::path> files;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      char name[64];
      std::snprintf(name, sizeof name, "%s%02zu.png", prefix.c_str(), i);
      files.push_back(dir_ / name);
      EXPECT_TRUE(cv::imwrite(files.back().string(), renderer.render(poses[i].R, poses[i].t)));
    }
    return files;
  }

  // One renderer for all tests: undistorting its sample grid is the slow part.
  static const ChessboardRenderer& renderer() {
    static const ChessboardRenderer r(kK, kDistortion, Chessboard{cv::Size(9, 6), 0.025});
    return r;
  }

  Chessboard board_{cv::Size(9, 6), 0.025};
  fs::path dir_;
};

TEST_F(CalibChessboard, RecoversTrueIntrinsics) {
  const ChessboardRenderer& renderer = this->renderer();
  const auto poses = boardPoses(15, board_, 5);
  ASSERT_EQ(poses.size(), 15u);
  renderSet(poses, "view", renderer);
  const auto images = listImages(dir_);
  ASSERT_TRUE(images.ok()) << images.error().str();
  const auto calib = calibrateIntrinsics(*images, board_);
  ASSERT_TRUE(calib.ok()) << calib.error().str();
  // Corners of anti-aliased renders are found to ~0.05-0.1 px; over 15
  // tilted views that pins the focal length to ~0.1-0.2%. 1% leaves room
  // for the renderer's own sampling bias and still catches a wrong model
  // (e.g. distortion ignored moves fx by several %).
  EXPECT_NEAR(calib->K(0, 0), kK(0, 0), 0.01 * kK(0, 0));
  EXPECT_NEAR(calib->K(1, 1), kK(1, 1), 0.01 * kK(1, 1));
  // Principal point: 1% of the image size.
  EXPECT_NEAR(calib->K(0, 2), kK(0, 2), 0.01 * kImage.width);
  EXPECT_NEAR(calib->K(1, 2), kK(1, 2), 0.01 * kImage.height);
  ASSERT_GE(calib->distortion.size(), 2u);
  EXPECT_NEAR(calib->distortion[0], kDistortion[0], 0.03);  // k1 to ~20%: it trades off with k2, k3
  EXPECT_LT(calib->rms_px, 0.3);
  ASSERT_EQ(calib->views.size(), 15u);
  for (const auto& v : calib->views) EXPECT_LT(v.rms_px, 0.5) << v.image;
  EXPECT_EQ(calib->image_size, kImage);
  const auto in = calib->intrinsics();
  EXPECT_EQ(in.width(), 640u);
  EXPECT_EQ(in.distortion_size(), 5);
}

TEST_F(CalibChessboard, BoardNotFoundNamesEachImage) {
  const ChessboardRenderer& renderer = this->renderer();
  auto files = renderSet(boardPoses(4, board_, 9), "good", renderer);
  const fs::path blank = dir_ / "blank.png";
  const fs::path noise = dir_ / "cropped.png";
  ASSERT_TRUE(cv::imwrite(blank.string(), cv::Mat(kImage, CV_8U, cv::Scalar(128))));
  // The board half out of view: the usual way a view is lost.
  cv::Mat cropped = cv::imread(files[0].string(), cv::IMREAD_GRAYSCALE);
  cropped(cv::Rect(kImage.width / 2, 0, kImage.width / 2, kImage.height)).setTo(90);
  ASSERT_TRUE(cv::imwrite(noise.string(), cropped));
  files.push_back(blank);
  files.push_back(noise);
  const auto strict = calibrateIntrinsics(files, board_);
  ASSERT_FALSE(strict.ok());
  EXPECT_NE(strict.error().str().find(blank.string() + ": chessboard 9x6 not found"), std::string::npos) << strict.error().str();
  EXPECT_NE(strict.error().str().find(noise.string() + ": chessboard 9x6 not found"), std::string::npos) << strict.error().str();
  EXPECT_EQ(strict.error().str().find("good"), std::string::npos) << "images with a board are not named";

  const auto lenient = calibrateIntrinsics(files, board_, true);
  ASSERT_TRUE(lenient.ok()) << lenient.error().str();
  EXPECT_EQ(lenient->views.size(), 4u);
  EXPECT_EQ(lenient->skipped, (std::vector<std::string>{blank.string(), noise.string()}));

  const auto unreadable = findChessboard(dir_ / "absent.png", board_, nullptr);
  ASSERT_FALSE(unreadable.ok());
  EXPECT_NE(unreadable.error().str().find("absent.png: cannot read"), std::string::npos);
}

TEST_F(CalibChessboard, StereoRecoversRelativePose) {
  // Second camera 6 cm to the right, turned 3.5 degrees towards the board.
  cv::Matx33d R_rel;
  cv::Rodrigues(cv::Vec3d(0, -0.06, 0.01), R_rel);
  const cv::Vec3d t_rel(-0.06, 0.005, 0.005);
  const ChessboardRenderer& renderer = this->renderer();
  std::vector<Pose> first, second;
  for (const Pose& p : boardPoses(100, board_, 21)) {
    const Pose q{R_rel * p.R, R_rel * p.t + t_rel};
    if (!inView(q, board_)) continue;
    first.push_back(p);
    second.push_back(q);
    if (first.size() == 8) break;
  }
  ASSERT_EQ(first.size(), 8u);
  const auto a = renderSet(first, "a", renderer);
  const auto b = renderSet(second, "b", renderer);
  config::Intrinsics in;
  in.set_fx(kK(0, 0));
  in.set_fy(kK(1, 1));
  in.set_cx(kK(0, 2));
  in.set_cy(kK(1, 2));
  for (double d : kDistortion) in.add_distortion(d);
  const auto pose = calibrateStereo(a, b, board_, in, in);
  ASSERT_TRUE(pose.ok()) << pose.error().str();
  // With exact intrinsics and ~0.1 px corners at 0.5 m: about 1 mm and
  // 0.1 degree; tolerances 3 mm and 0.3 degree (5e-3 rad).
  EXPECT_LT(cv::norm(pose->t - t_rel), 0.003) << pose->t;
  cv::Vec3d err;
  cv::Rodrigues(pose->R * R_rel.t(), err);
  EXPECT_LT(cv::norm(err), 5e-3);
  EXPECT_LT(pose->rms_px, 0.3);
  EXPECT_EQ(pose->views.size(), 8u);

  const std::vector<fs::path> fewer(b.begin(), b.begin() + 3);
  EXPECT_FALSE(calibrateStereo(a, fewer, board_, in, in).ok());
}

TEST_F(CalibChessboard, PnpRecoversWorldPose) {
  const auto cam = cameraLookingAt("cam", cv::Matx33d(800, 0, 640, 0, 800, 360, 0, 0, 1), {-0.1, 0.01, 0, 0, 0},
                                   {10, -6, 4}, {0, 0, 0}, {1280, 720});
  ASSERT_TRUE(cam.ok()) << cam.error().str();
  // Surveyed points: seven ground marks and one pole top, the layout a
  // site survey gives and the one that breaks cv::solvePnP's iterative
  // solver alone (its DLT start is degenerate for nearly planar points).
  const std::vector<cv::Point3d> world = {{0, 0, 0},  {4, 0, 0},  {4, 3, 0}, {0, 3, 0},
                                          {2, 1.5, 0}, {-2, 1, 0}, {1, -2, 0}, {0, 0, 2.5}};
  std::ofstream file(dir_ / "points.txt");
  file << "# X Y Z u v\n";
  for (const auto& w : world) {
    const cv::Point2d px = *cam->project(w);
    file << w.x << " " << w.y << " " << w.z << " " << px.x << " " << px.y << "\n";
  }
  file.close();
  const auto points = readWorldPoints(dir_ / "points.txt");
  ASSERT_TRUE(points.ok()) << points.error().str();
  ASSERT_EQ(points->size(), world.size());
  const auto calib = cam->toCalibration();
  const auto pose = solveWorldPose(*points, calib.intrinsics());
  ASSERT_TRUE(pose.ok()) << pose.error().str();
  // The pixels are written with 6 significant digits (~1e-3 px), which
  // limits the pose to ~1e-4 m at 12 m; 1 mm tolerance.
  EXPECT_LT(cv::norm(pose->t - cam->t()), 1e-3);
  EXPECT_LT(cv::norm(pose->R - cam->R(), cv::NORM_INF), 1e-4);
  EXPECT_LT(pose->rms_px, 0.01);

  std::ofstream(dir_ / "bad.txt") << "1 2 3 4 5\n1 2 three 4 5\n";
  const auto bad = readWorldPoints(dir_ / "bad.txt");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().str().find("bad.txt:2: expected 5 numbers"), std::string::npos) << bad.error().str();
  const std::vector<WorldPointPixel> three(points->begin(), points->begin() + 3);
  EXPECT_FALSE(solveWorldPose(three, calib.intrinsics()).ok());
}

TEST(CalibBoardSpec, Parses) {
  const auto b = parseChessboard("9x6", 0.025);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->inner_corners, cv::Size(9, 6));
  EXPECT_EQ(b->objectPoints().size(), 54u);
  EXPECT_FLOAT_EQ(b->objectPoints()[10].x, 0.025f);
  EXPECT_FLOAT_EQ(b->objectPoints()[10].y, 0.025f);
  EXPECT_FALSE(parseChessboard("9by6", 0.025).ok());
  EXPECT_FALSE(parseChessboard("9x", 0.025).ok());
  EXPECT_FALSE(parseChessboard("1x6", 0.025).ok());
  EXPECT_FALSE(parseChessboard("9x6", 0).ok());
}

}  // namespace
}  // namespace panoptes::geometry
