// Camera pictures: the latest frame with its tracks drawn, encoded once per
// frame and width, and the pace per viewer.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "panoptes/common/frame_codec.hpp"
#include "panoptes/console/frames.hpp"

namespace panoptes::console {
namespace {

constexpr Nanos kMs = kNsPerMs;

std::shared_ptr<const msg::Frame> frame(const std::string& cam, std::uint64_t seq, msg::Encoding enc) {
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(40, 40, 40));
  auto f = std::make_shared<msg::Frame>();
  f->set_camera_id(cam);
  f->set_seq(seq);
  f->set_capture_time_ns(static_cast<Nanos>(seq) * 66 * kMs);
  EXPECT_TRUE(encodeFrame(img, enc, 90, f.get()));
  return f;
}

cv::Mat decode(const Picture& p) {
  return cv::imdecode(std::vector<std::uint8_t>(p.jpeg->begin(), p.jpeg->end()), cv::IMREAD_COLOR);
}

TEST(ConsolePictures, LatestFrameWithItsTracksAtTheAskedWidth) {
  for (const auto enc : {msg::BGR8, msg::JPEG}) {
    FrameStore store(80);
    EXPECT_FALSE(store.picture("cam1", 0));
    store.put(frame("cam1", 1, enc), 5);
    msg::Tracks2D tr;
    tr.set_camera_id("cam1");
    tr.set_width(640);
    tr.set_height(480);
    auto* t = tr.add_tracks();
    t->set_id(4);
    t->set_state(msg::CONFIRMED);
    t->mutable_box()->set_x(100);
    t->mutable_box()->set_y(100);
    t->mutable_box()->set_w(80);
    t->mutable_box()->set_h(200);
    store.putTracks(tr);
    auto full = store.picture("cam1", 0);
    ASSERT_TRUE(full);
    EXPECT_EQ(full->seq, 1u);
    EXPECT_EQ(full->tracks, 1u);
    EXPECT_EQ(full->received_ns, 5);
    cv::Mat img = decode(*full);
    ASSERT_EQ(img.cols, 640);
    // The box's left edge is drawn in a bright colour on the grey ground.
    const cv::Vec3b edge = img.at<cv::Vec3b>(200, 100), ground = img.at<cv::Vec3b>(200, 300);
    EXPECT_GT(edge[0] + edge[1] + edge[2], ground[0] + ground[1] + ground[2] + 200);
    auto small = store.picture("cam1", 320);
    ASSERT_TRUE(small);
    img = decode(*small);
    EXPECT_EQ(img.cols, 320);
    EXPECT_EQ(img.rows, 240);
    // Asked again: the same encoding, not a new one.
    const auto before = store.encoded();
    EXPECT_EQ(store.picture("cam1", 320)->jpeg, small->jpeg);
    EXPECT_EQ(store.encoded(), before);
    store.put(frame("cam1", 2, enc), 6);
    EXPECT_EQ(store.latestSeq("cam1"), 2u);
    EXPECT_EQ(store.picture("cam1", 320)->seq, 2u);
    EXPECT_EQ(store.encoded(), before + 1);
    store.forget("cam1");
    EXPECT_EQ(store.latestSeq("cam1"), 0u);
  }
}

TEST(ConsolePictures, ABrokenFrameSaysWhy) {
  FrameStore store(80);
  auto f = std::make_shared<msg::Frame>(*frame("cam1", 1, msg::JPEG));
  f->set_data(std::string("\xff\xd8 not really a jpeg"));
  store.put(f, 1);
  std::string error;
  EXPECT_FALSE(store.picture("cam1", 0, &error));
  EXPECT_FALSE(error.empty());
}

TEST(ConsolePictures, EachViewerIsPaced) {
  Pacer p(5);  // 200 ms apart
  EXPECT_EQ(p.book("v1", "cam1", 0), 0);
  EXPECT_EQ(p.book("v1", "cam1", 50 * kMs), 150 * kMs);  // the next one waits
  EXPECT_FALSE(p.book("v1", "cam1", 60 * kMs));           // a third in parallel is refused
  EXPECT_EQ(p.book("v2", "cam1", 60 * kMs), 0);            // another viewer is not slowed
  EXPECT_EQ(p.book("v1", "cam2", 60 * kMs), 0);            // nor another camera
  EXPECT_EQ(p.book("v1", "cam1", 1000 * kMs), 0);
  p.prune(100'000 * kMs, 1000 * kMs);
  EXPECT_EQ(p.book("v1", "cam1", 100'000 * kMs), 0);
}

}  // namespace
}  // namespace panoptes::console
