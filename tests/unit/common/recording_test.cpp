// The recording file (common/include/panoptes/common/recording.hpp) and the
// track overlay, on real files in a temporary folder.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "panoptes/common/frame_codec.hpp"
#include "panoptes/common/recording.hpp"
#include "panoptes/common/track_overlay.hpp"

namespace panoptes {
namespace {

namespace fs = std::filesystem;

class RecordingFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("panoptes-recording-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A frame of `seq` as JPEG (a gradient with a bright square that moves),
  // with one track.
  static msg::RecordedFrame frame(std::uint64_t seq) {
    cv::Mat image(120, 160, CV_8UC3, cv::Scalar(40, 60, 80));
    cv::rectangle(image, cv::Rect(static_cast<int>(10 + seq), 30, 20, 40), cv::Scalar(250, 250, 250), cv::FILLED);
    msg::RecordedFrame r;
    EXPECT_TRUE(encodeFrame(image, msg::JPEG, 85, r.mutable_frame()));
    r.mutable_frame()->set_camera_id("cam1");
    r.mutable_frame()->set_seq(seq);
    r.mutable_frame()->set_nominal_fps(15);
    auto* t = r.mutable_tracks()->add_tracks();
    t->set_id(7);
    t->set_state(msg::CONFIRMED);
    t->set_method(msg::CCOEFF_NORMED);
    t->mutable_box()->set_x(10.0 + static_cast<double>(seq));
    t->mutable_box()->set_y(30);
    t->mutable_box()->set_w(20);
    t->mutable_box()->set_h(40);
    t->mutable_foot()->set_x(20.0 + static_cast<double>(seq));
    t->mutable_foot()->set_y(70);
    r.set_received_ns(static_cast<std::int64_t>(seq) * 1000);
    return r;
  }

  fs::path write(int frames) {
    const fs::path p = dir_ / "cam1.rec";
    std::string error;
    auto w = RecordingWriter::create(p, "cam1", &error);
    EXPECT_TRUE(w) << error;
    for (int i = 1; i <= frames; ++i) EXPECT_TRUE(w->append(frame(static_cast<std::uint64_t>(i)), &error)) << error;
    EXPECT_EQ(w->records(), static_cast<std::uint64_t>(frames));
    EXPECT_EQ(w->bytes(), fs::file_size(p));
    return p;
  }

  fs::path dir_;
};

TEST_F(RecordingFile, RoundTripKeepsFramesAndTracksInOrder) {
  const fs::path p = write(5);
  std::string error;
  auto r = RecordingReader::open(p, &error);
  ASSERT_TRUE(r) << error;
  EXPECT_EQ(r->cameraId(), "cam1");
  for (std::uint64_t seq = 1; seq <= 5; ++seq) {
    auto f = r->next();
    ASSERT_TRUE(f) << seq;
    EXPECT_EQ(f->frame().seq(), seq);
    EXPECT_EQ(f->received_ns(), static_cast<std::int64_t>(seq) * 1000);
    ASSERT_EQ(f->tracks().tracks_size(), 1);
    EXPECT_EQ(f->tracks().tracks(0).id(), 7u);
    EXPECT_EQ(decodeFrame(f->frame()).size(), cv::Size(160, 120));
  }
  EXPECT_FALSE(r->next());
  EXPECT_EQ(r->problems(), "");
  EXPECT_EQ(r->stats().records, 5u);
}

TEST_F(RecordingFile, FileCutShortEndsAtItsLastWholeRecord) {
  const fs::path p = write(4);
  fs::resize_file(p, fs::file_size(p) - 10);  // the last record torn
  std::string error;
  auto r = RecordingReader::open(p, &error);
  ASSERT_TRUE(r) << error;
  int n = 0;
  while (r->next()) ++n;
  EXPECT_EQ(n, 3);
  EXPECT_NE(r->problems().find("cut short"), std::string::npos) << r->problems();
  EXPECT_GT(r->stats().trailing_bytes, 0u);
}

TEST_F(RecordingFile, FlippedByteSkipsOneRecordAndReadsOn) {
  const fs::path p = write(3);
  // The middle of the file is inside record 2's JPEG (each record is the
  // same size, give or take).
  std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
  const auto at = static_cast<std::streamoff>(fs::file_size(p) / 2);
  f.seekg(at);
  char c = 0;
  f.read(&c, 1);
  c = static_cast<char>(c ^ 0x5A);
  f.seekp(at);
  f.write(&c, 1);
  f.close();
  std::string error;
  auto r = RecordingReader::open(p, &error);
  ASSERT_TRUE(r) << error;
  std::vector<std::uint64_t> seqs;
  while (auto fr = r->next()) seqs.push_back(fr->frame().seq());
  EXPECT_EQ(seqs, (std::vector<std::uint64_t>{1, 3}));
  EXPECT_EQ(r->stats().corrupt, 1u);
  EXPECT_NE(r->problems().find("CRC"), std::string::npos) << r->problems();
}

TEST_F(RecordingFile, NotARecordingIsRefusedWithItsPath) {
  const fs::path p = dir_ / "video.avi";
  std::ofstream(p) << "RIFF....AVI LIST";
  std::string error;
  EXPECT_FALSE(RecordingReader::open(p, &error));
  EXPECT_NE(error.find(p.string()), std::string::npos) << error;
  EXPECT_NE(error.find("not a Panoptes recording"), std::string::npos) << error;
  EXPECT_FALSE(RecordingReader::open(dir_ / "missing.rec", &error));
  EXPECT_NE(error.find("cannot open"), std::string::npos) << error;
  EXPECT_FALSE(RecordingWriter::create(dir_ / "no" / "such" / "dir.rec", "cam1", &error));
  EXPECT_NE(error.find("cannot create"), std::string::npos) << error;
}

TEST_F(RecordingFile, HugeLengthIsDamageNotAnAllocation) {
  const fs::path p = write(1);
  {
    std::ofstream f(p, std::ios::app | std::ios::binary);
    const char header[12] = {'P', 'X', 'R', 'F', '\xff', '\xff', '\xff', '\x7f', 0, 0, 0, 0};
    f.write(header, sizeof header);
  }
  std::string error;
  auto r = RecordingReader::open(p, &error);
  ASSERT_TRUE(r) << error;
  EXPECT_TRUE(r->next());
  EXPECT_FALSE(r->next());
  EXPECT_NE(r->problems().find("bad record header"), std::string::npos) << r->problems();
}

TEST(TrackOverlay, DrawsConfirmedTracksWithTheirPathAndForgetsEndedOnes) {
  TrackOverlay overlay(3);
  msg::Tracks2D tracks;
  auto* t = tracks.add_tracks();
  t->set_id(1);
  t->set_state(msg::CONFIRMED);
  t->set_method(msg::DETECTION);
  t->mutable_box()->set_x(20);
  t->mutable_box()->set_y(20);
  t->mutable_box()->set_w(30);
  t->mutable_box()->set_h(50);
  auto* tentative = tracks.add_tracks();
  *tentative = *t;
  tentative->set_id(2);
  tentative->set_state(msg::TENTATIVE);
  tentative->mutable_box()->set_x(100);
  cv::Mat image(120, 160, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int i = 0; i < 5; ++i) {
    t->mutable_foot()->set_x(35 + i);
    t->mutable_foot()->set_y(70);
    image.setTo(cv::Scalar(0, 0, 0));
    overlay.draw(image, tracks);
  }
  // The confirmed box's edge is drawn, the tentative one is not.
  EXPECT_NE(image.at<cv::Vec3b>(20, 35), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(image.at<cv::Vec3b>(45, 100), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(image.at<cv::Vec3b>(45, 101), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(overlay.tracked(), 2u);
  t->set_state(msg::DELETED);
  tentative->set_state(msg::DELETED);
  overlay.draw(image, tracks);
  EXPECT_EQ(overlay.tracked(), 0u);
}

}  // namespace
}  // namespace panoptes
