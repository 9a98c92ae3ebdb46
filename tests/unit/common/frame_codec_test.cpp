// Frames between cv::Mat and msg::Frame: raw wraps, JPEG round trips, and
// a JPEG that lies about its size, is cut short or is not one is an error
// naming what is wrong, never a crash or a grey-filled image.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "panoptes/common/frame_codec.hpp"

namespace panoptes {
namespace {

cv::Mat picture() {
  cv::Mat m(48, 64, CV_8UC3, cv::Scalar(40, 90, 160));
  cv::rectangle(m, cv::Rect(10, 8, 20, 30), cv::Scalar(200, 30, 10), cv::FILLED);
  return m;
}

msg::Frame jpeg(int quality = 85) {
  msg::Frame f;
  std::string error;
  EXPECT_TRUE(encodeFrame(picture(), msg::JPEG, quality, &f, &error)) << error;
  return f;
}

TEST(FrameCodec, RawIsWrappedWithoutACopy) {
  msg::Frame f;
  ASSERT_TRUE(encodeFrame(picture(), msg::BGR8, 0, &f));
  const cv::Mat m = decodeFrame(f);
  ASSERT_EQ(m.size(), cv::Size(64, 48));
  EXPECT_EQ(static_cast<const void*>(m.data), static_cast<const void*>(f.data().data()));
}

TEST(FrameCodec, JpegRoundTripsAtItsSize) {
  const msg::Frame f = jpeg();
  EXPECT_EQ(jpegSize(f.data()), cv::Size(64, 48));
  EXPECT_TRUE(jpegEnds(f.data()));
  std::string error;
  const cv::Mat m = decodeFrame(f, &error);
  ASSERT_FALSE(m.empty()) << error;
  ASSERT_EQ(m.type(), CV_8UC3);
  EXPECT_LT(cv::norm(m, picture(), cv::NORM_L1) / m.total(), 12.0);  // lossy, but close
}

TEST(FrameCodec, JpegOfAnotherSizeIsRefused) {
  msg::Frame f = jpeg();
  f.set_width(640);
  f.set_height(480);
  std::string error;
  EXPECT_TRUE(decodeFrame(f, &error).empty());
  EXPECT_NE(error.find("says 640x480 but its JPEG header says 64x48"), std::string::npos) << error;
}

TEST(FrameCodec, TruncatedJpegIsRefused) {
  msg::Frame f = jpeg();
  f.mutable_data()->resize(f.data().size() / 2);
  std::string error;
  EXPECT_TRUE(decodeFrame(f, &error).empty());
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
}

TEST(FrameCodec, CorruptJpegIsRefused) {
  msg::Frame f = jpeg();
  // Every byte after the start marker garbled: no header survives.
  for (std::size_t i = 2; i < f.data().size(); ++i) (*f.mutable_data())[i] = static_cast<char>(0x5A);
  std::string error;
  EXPECT_TRUE(decodeFrame(f, &error).empty());
  EXPECT_NE(error.find("corrupt"), std::string::npos) << error;
  // Only a start marker, or nothing at all.
  f.set_data(std::string("\xFF\xD8", 2));
  EXPECT_TRUE(decodeFrame(f, &error).empty());
  f.clear_data();
  EXPECT_TRUE(decodeFrame(f, &error).empty());
  // A segment whose length runs past the end.
  f.set_data(std::string("\xFF\xD8\xFF\xC0\x7F\xFF", 6));
  EXPECT_FALSE(jpegSize(f.data()).has_value());
  EXPECT_TRUE(decodeFrame(f, &error).empty());
}

TEST(FrameCodec, JpegWhoseScanIsGarbledDoesNotCrash) {
  msg::Frame f = jpeg();
  // Header intact, entropy-coded data garbled: libjpeg decodes something or
  // refuses; either way no crash and, when it decodes, the declared size.
  const std::size_t n = f.data().size();
  for (std::size_t i = n / 2; i < n - 2; ++i) (*f.mutable_data())[i] = static_cast<char>(i * 31);
  std::string error;
  const cv::Mat m = decodeFrame(f, &error);
  if (!m.empty()) EXPECT_EQ(m.size(), cv::Size(64, 48));
  else EXPECT_FALSE(error.empty());
}

// What a camera sends: its encoding always, its size where the site fixes
// it (resize first, else the calibration's image size).
TEST(FrameShape, TheCamerasEncodingAndFixedSize) {
  config::Camera cam;
  cam.set_id("cam1");
  cam.set_encoding(config::FRAME_JPEG);
  msg::Frame f;
  f.set_camera_id("cam1");
  f.set_encoding(msg::JPEG);
  f.set_width(1280);
  f.set_height(720);
  EXPECT_EQ(checkFrameShape(f, frameShapeOf(cam)), "") << "no size fixed: any";
  EXPECT_EQ(checkFrameShape(f, frameShapeOf(cam, {1280, 720})), "");
  EXPECT_EQ(checkFrameShape(f, frameShapeOf(cam, {640, 480})), "frame of 1280x720, camera cam1 sends 640x480");
  cam.set_resize_width(1280);
  cam.set_resize_height(720);
  EXPECT_EQ(checkFrameShape(f, frameShapeOf(cam, {640, 480})), "") << "the resize is what goes out";
  f.set_encoding(msg::BGR8);
  EXPECT_EQ(checkFrameShape(f, frameShapeOf(cam)), "frame encoded BGR8, camera cam1 sends JPEG");
  config::Camera plain;  // the default encoding
  EXPECT_EQ(frameShapeOf(plain).encoding, msg::BGR8);
}

// The tracker's frozen-picture count: a repeat of the bytes, size and
// encoding counts up, any change (one grey level, another shape) is 0.
TEST(PictureRepeats, CountsTheSamePictureInARowAndResetsOnAnyChange) {
  msg::Frame a;
  a.set_width(2);
  a.set_height(1);
  a.set_encoding(msg::BGR8);
  a.set_data(std::string(6, '\x10'));
  PictureRepeats r;
  EXPECT_EQ(r.observe(a), 0u) << "the first picture is new";
  EXPECT_EQ(r.observe(a), 1u);
  EXPECT_EQ(r.observe(a), 2u);
  msg::Frame b = a;
  b.mutable_data()->at(5) = '\x11';  // one grey level of noise, in the last byte
  EXPECT_EQ(r.observe(b), 0u);
  EXPECT_EQ(r.observe(b), 1u);
  msg::Frame c = b;
  c.set_width(1);
  c.set_height(2);
  EXPECT_EQ(r.observe(c), 0u) << "the same bytes in another shape";
  c.set_encoding(msg::GRAY8);
  c.set_width(6);
  c.set_height(1);
  EXPECT_EQ(r.observe(c), 0u) << "the same bytes in another encoding";
  msg::Frame shorter = c;
  shorter.set_data(std::string(5, '\x10'));
  EXPECT_EQ(r.observe(shorter), 0u);
}

}  // namespace
}  // namespace panoptes
