// camera_node delivers every frame: of a video file (paced at its rate) and
// of the live synthetic source, over both vendors (camera on one, the
// subscriber on the other).
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "support/bus_fixture.hpp"
#include "support/process.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

std::string bin(const std::string& name) { return std::string(BIN_DIR) + "/" + name; }

class CameraDelivery : public ::testing::TestWithParam<testing::VendorPair> {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/camera-delivery-" + std::to_string(getpid());
    std::filesystem::create_directories(dir_);
    partition_ = testing::uniquePartition();
    sub_ = testing::openParticipant(GetParam().sub, partition_);
  }
  std::unique_ptr<testing::Process> camera(const std::string& site, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {bin("camera_node"), "--config", site, "--camera", "cam1", "--dds",
                                     std::string(bus::vendorName(GetParam().pub)), "--domain",
                                     std::to_string(testing::testDomain()), "--partition", partition_};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<testing::Process>(argv, std::vector<std::string>{}, dir_ + "/camera.log");
  }
  std::string dir_, partition_;
  std::unique_ptr<bus::Participant> sub_;
};

TEST_P(CameraDelivery, EveryFrameOfAVideoFile) {
  constexpr int kFrames = 45;  // 3 s at 15 fps
  const std::string video = dir_ + "/cam1.avi";
  {
    cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 15.0, cv::Size(640, 480));
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < kFrames; ++i) {
      cv::Mat f(480, 640, CV_8UC3, cv::Scalar(40, 80, 120));
      cv::circle(f, cv::Point(20 + 12 * i, 240), 30, cv::Scalar(255, 255, 255), -1);
      w.write(f);
    }
  }
  const std::string site = dir_ + "/site.pbtxt";
  std::ofstream(site) << "require_calibration: false\ncameras { id: \"cam1\" file { path: \"cam1.avi\" } }\n";
  // cam1's channel, as its tracker listens.
  bus::Subscriber<msg::Frame> frames(*sub_, bus::Topic::Frames, {}, 256, bus::Channels::one("cam1"));
  auto cam = camera(site, {"--exit-at-end", "--wait-for-subscriber", "10"});
  std::vector<msg::Frame> got;
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (got.size() < kFrames && std::chrono::steady_clock::now() < end)
    if (auto s = frames.wait(100ms)) got.push_back(std::move(s->msg));
  EXPECT_EQ(cam->wait(10s), 0) << "camera_node did not exit by itself at the end of the file";
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(got[static_cast<std::size_t>(i)].source_index(), static_cast<std::uint64_t>(i));
    EXPECT_EQ(got[static_cast<std::size_t>(i)].seq(), static_cast<std::uint64_t>(i + 1));
    EXPECT_EQ(got[static_cast<std::size_t>(i)].width(), 640u);
  }
  // Paced at the file's 15 fps: 45 frames span about 44/15 s.
  const double span = toSeconds(got.back().capture_time_ns() - got.front().capture_time_ns());
  EXPECT_NEAR(span, 44.0 / 15.0, 0.3);
  EXPECT_EQ(frames.stats().drops, 0u);
}

TEST_P(CameraDelivery, EveryFrameOfTheSyntheticSource) {
  const std::string site = dir_ + "/synthetic.pbtxt";
  const Nanos start = wallNs() + 3 * kNsPerSecond;
  {
    testing::Process p({bin("panoptes_site"), "--standard", "--out", site, "--start-ns", std::to_string(start)}, {},
                       dir_ + "/site.log");
    ASSERT_EQ(p.wait(30s), 0);
  }
  // Every channel, as tools listen.
  bus::Subscriber<msg::Frame> frames(*sub_, bus::Topic::Frames, {}, 256, bus::Channels::all());
  auto cam = camera(site, {"--wait-for-subscriber", "10"});
  constexpr std::size_t kFrames = 45;
  std::vector<msg::Frame> got;
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (got.size() < kFrames && std::chrono::steady_clock::now() < end)
    if (auto s = frames.wait(100ms)) got.push_back(std::move(s->msg));
  cam->signal(SIGTERM);
  EXPECT_EQ(cam->wait(5s), 0);
  ASSERT_EQ(got.size(), kFrames);
  // Frame k of the scenario is captured at start + k / 15 s, on every camera.
  for (std::size_t i = 0; i < kFrames; ++i) {
    const auto& f = got[i];
    EXPECT_EQ(f.seq(), i + 1) << "no frame is missing";
    const Nanos want = start + static_cast<Nanos>(static_cast<double>(f.source_index()) * 1e9 / 15.0);
    EXPECT_NEAR(static_cast<double>(f.capture_time_ns()), static_cast<double>(want), 1e3);
  }
  EXPECT_EQ(got.front().source_index(), 0u);
  EXPECT_EQ(frames.stats().drops, 0u);
}

// A missing file is refused at start with exit code 2 and a message naming it.
TEST(CameraNodeErrors, MissingFileNamesThePath) {
  const std::string dir = ::testing::TempDir() + "/camera-missing-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/site.pbtxt") << "require_calibration: false\ncameras { id: \"cam1\" file { path: \"nope.avi\" } }\n";
  testing::Process p({bin("camera_node"), "--config", dir + "/site.pbtxt", "--camera", "cam1"}, {}, dir + "/log");
  EXPECT_EQ(p.wait(20s), 2);
  std::ifstream log(dir + "/log");
  std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("nope.avi"), std::string::npos) << text;
}

const testing::VendorPair kCrossPairs[] = {{bus::Vendor::CycloneDds, bus::Vendor::FastDds},
                                           {bus::Vendor::FastDds, bus::Vendor::CycloneDds}};
INSTANTIATE_TEST_SUITE_P(CrossVendor, CameraDelivery, ::testing::ValuesIn(kCrossPairs), testing::pairName);

}  // namespace
}  // namespace panoptes
