// Frame sources without any bus: video file (whole, truncated, missing,
// garbage, looping), image folder, capture with reconnect and backoff,
// synthetic, and the factory from a Camera config.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <google/protobuf/text_format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/sim/world.hpp"
#include "panoptes/sources/source.hpp"

namespace fs = std::filesystem;
using namespace panoptes::sources;

namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("panoptes_sources_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// Frame k: a grey level that identifies it (8 * k + 20), with a little
// structure so the encoder has something to do.
cv::Mat numbered(int k, cv::Size size = {160, 120}) {
  cv::Mat m(size, CV_8UC3, cv::Scalar::all(8 * k + 20));
  cv::rectangle(m, cv::Rect(10, 10, 30, 30), cv::Scalar(255, 0, 0), cv::FILLED);
  return m;
}

// Which numbered frame `m` is (from the mean grey outside the square).
int whichFrame(const cv::Mat& m) {
  const double grey = cv::mean(m(cv::Rect(60, 60, 80, 50)))[1];
  return static_cast<int>(std::lround((grey - 20) / 8));
}

fs::path writeVideo(const fs::path& dir, int frames, double fps = 10) {
  const fs::path p = dir / "clip.avi";
  cv::VideoWriter w(p.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(160, 120));
  if (!w.isOpened()) throw std::runtime_error("cannot write " + p.string());
  for (int k = 0; k < frames; ++k) w.write(numbered(k));
  w.release();
  return p;
}

}  // namespace

TEST(SourcesVideoFile, DeliversEveryFrameThenEnds) {
  const fs::path dir = tempDir("every");
  const fs::path path = writeVideo(dir, 25);
  VideoFileSource src({path, false, true});
  ASSERT_EQ(src.state(), SourceState::kOk) << src.message();
  EXPECT_DOUBLE_EQ(src.nominalFps(), 10.0);
  std::int64_t now = 5 * kSecond;
  for (int k = 0; k < 25; ++k) {
    auto f = src.next(now);
    ASSERT_TRUE(f) << "frame " << k << ": " << src.message();
    EXPECT_EQ(f->index, static_cast<std::uint64_t>(k));
    EXPECT_EQ(f->capture_time_ns, now);
    EXPECT_EQ(whichFrame(f->bgr), k);
    // Real-time pacing: the next frame is due 1/fps after the first one.
    ASSERT_TRUE(src.nextDueNs());
    EXPECT_EQ(*src.nextDueNs(), 5 * kSecond + (k + 1) * kSecond / 10);
    now = *src.nextDueNs();
  }
  EXPECT_FALSE(src.next(now));
  EXPECT_EQ(src.state(), SourceState::kEnded);
  EXPECT_EQ(src.delivered(), 25u);
  EXPECT_NE(src.message().find("after 25 frames"), std::string::npos) << src.message();
  EXPECT_FALSE(src.next(now));  // stays ended
  fs::remove_all(dir);
}

TEST(SourcesVideoFile, LoopStartsAgain) {
  const fs::path dir = tempDir("loop");
  VideoFileSource src({writeVideo(dir, 6), true, false});
  for (int k = 0; k < 15; ++k) {
    auto f = src.next(0);
    ASSERT_TRUE(f) << src.message();
    EXPECT_EQ(f->index, static_cast<std::uint64_t>(k % 6));
    EXPECT_EQ(whichFrame(f->bgr), k % 6);
  }
  EXPECT_EQ(src.state(), SourceState::kOk);
  fs::remove_all(dir);
}

TEST(SourcesVideoFile, TruncatedFileDeliversWhatItHasThenSaysWhereItStopped) {
  const fs::path dir = tempDir("truncated");
  const fs::path path = writeVideo(dir, 40);
  fs::resize_file(path, fs::file_size(path) / 2);
  VideoFileSource src({path, false, false});
  if (src.state() == SourceState::kError) {
    // Some backends refuse a file without its index: then the error must say so.
    EXPECT_NE(src.message().find(path.string()), std::string::npos);
    GTEST_SKIP() << "backend does not open truncated AVI: " << src.message();
  }
  int got = 0;
  for (int guard = 0; guard < 100; ++guard) {
    auto f = src.next(0);
    if (!f) break;
    EXPECT_EQ(f->index, static_cast<std::uint64_t>(got));
    ++got;
  }
  EXPECT_GT(got, 0);
  EXPECT_LT(got, 40);
  EXPECT_EQ(src.state(), SourceState::kEnded);
  EXPECT_NE(src.message().find(path.string()), std::string::npos) << src.message();
  EXPECT_NE(src.message().find("stopped at frame index " + std::to_string(got)), std::string::npos)
      << src.message();
  if (src.claimedFrames() > got) {
    EXPECT_NE(src.message().find("truncated"), std::string::npos) << src.message();
  }
  fs::remove_all(dir);
}

TEST(SourcesVideoFile, MissingFileIsAnErrorNamingThePath) {
  VideoFileSource src({"/nonexistent/panoptes/clip.avi", false, true});
  EXPECT_EQ(src.state(), SourceState::kError);
  EXPECT_NE(src.message().find("/nonexistent/panoptes/clip.avi"), std::string::npos) << src.message();
  EXPECT_FALSE(src.next(0));
  EXPECT_EQ(src.state(), SourceState::kError);
}

TEST(SourcesVideoFile, FileThatIsNotAVideoIsAnError) {
  const fs::path dir = tempDir("garbage");
  const fs::path path = dir / "notes.avi";
  std::ofstream(path) << "this is not a video\n";
  VideoFileSource src({path, false, true});
  if (src.state() != SourceState::kError) {
    EXPECT_FALSE(src.next(0));
  }
  EXPECT_EQ(src.state(), SourceState::kError);
  EXPECT_NE(src.message().find(path.string()), std::string::npos) << src.message();
  fs::remove_all(dir);
}

TEST(SourcesImageFolder, ReadsMatchingFilesInNameOrder) {
  const fs::path dir = tempDir("folder");
  // Written out of order; a file that does not match the pattern.
  for (int k : {3, 0, 4, 1, 2}) cv::imwrite((dir / ("img_" + std::to_string(k) + ".png")).string(), numbered(k));
  std::ofstream(dir / "readme.txt") << "not an image";
  ImageFolderSource::Options o;
  o.path = dir;
  o.pattern = "img_*.png";
  o.fps = 5;
  ImageFolderSource src(o);
  ASSERT_EQ(src.state(), SourceState::kOk) << src.message();
  ASSERT_EQ(src.files().size(), 5u);
  for (int k = 0; k < 5; ++k) {
    auto f = src.next(k * kSecond);
    ASSERT_TRUE(f) << src.message();
    EXPECT_EQ(whichFrame(f->bgr), k);  // PNG is lossless: exact
    EXPECT_EQ(f->index, static_cast<std::uint64_t>(k));
  }
  EXPECT_FALSE(src.next(9 * kSecond));
  EXPECT_EQ(src.state(), SourceState::kEnded);
  fs::remove_all(dir);
}

TEST(SourcesImageFolder, MissingOrEmptyFolderIsAnError) {
  ImageFolderSource::Options o;
  o.path = "/nonexistent/panoptes/frames";
  ImageFolderSource missing(o);
  EXPECT_EQ(missing.state(), SourceState::kError);
  EXPECT_NE(missing.message().find("/nonexistent/panoptes/frames"), std::string::npos);
  const fs::path dir = tempDir("empty");
  o.path = dir;
  ImageFolderSource empty(o);
  EXPECT_EQ(empty.state(), SourceState::kError);
  EXPECT_NE(empty.message().find("*.png"), std::string::npos) << empty.message();
  fs::remove_all(dir);
}

TEST(SourcesCapture, UnreachableUrlBacksOffExponentially) {
  CaptureSource::Options o;
  o.url = "/nonexistent/panoptes/stream.avi";
  o.reconnect_initial_s = 0.5;
  o.reconnect_max_s = 3;
  CaptureSource src(o);
  std::int64_t now = 100 * kSecond;
  EXPECT_FALSE(src.next(now));
  EXPECT_EQ(src.state(), SourceState::kOffline);
  EXPECT_NE(src.message().find(o.url), std::string::npos) << src.message();
  // Waits double from 0.5 s and stop at 3 s.
  const double waits[] = {0.5, 1, 2, 3, 3};
  for (double wait : waits) {
    ASSERT_TRUE(src.nextDueNs());
    const std::int64_t due = *src.nextDueNs();
    EXPECT_EQ(due - now, static_cast<std::int64_t>(wait * kSecond));
    EXPECT_FALSE(src.next(due - 1));          // before the retry: no attempt
    EXPECT_EQ(*src.nextDueNs(), due);
    now = due;
    EXPECT_FALSE(src.next(now));              // the retry fails again
    EXPECT_EQ(src.state(), SourceState::kOffline);
  }
}

TEST(SourcesCapture, ReconnectsWhenTheStreamStops) {
  // A file opened as a stream: at its end the stream "drops" and the source
  // reconnects after the backoff, continuing the frame count.
  const fs::path dir = tempDir("capture");
  CaptureSource::Options o;
  o.url = writeVideo(dir, 5).string();
  o.reconnect_initial_s = 0.25;
  CaptureSource src(o);
  std::int64_t now = 0;
  for (int k = 0; k < 5; ++k) {
    auto f = src.next(now);
    ASSERT_TRUE(f) << src.message();
    EXPECT_EQ(f->index, static_cast<std::uint64_t>(k));
  }
  EXPECT_FALSE(src.next(now));
  EXPECT_EQ(src.state(), SourceState::kOffline);
  EXPECT_NE(src.message().find("stopped after 5 frames"), std::string::npos) << src.message();
  ASSERT_TRUE(src.nextDueNs());
  EXPECT_EQ(*src.nextDueNs(), kSecond / 4);
  now = *src.nextDueNs();
  auto f = src.next(now);
  ASSERT_TRUE(f) << src.message();
  EXPECT_EQ(f->index, 5u);
  EXPECT_EQ(whichFrame(f->bgr), 0);
  EXPECT_EQ(src.state(), SourceState::kOk);
  EXPECT_EQ(src.reconnects(), 1);
  EXPECT_DOUBLE_EQ(src.backoffS(), 0.25);  // reset by the delivered frame
  fs::remove_all(dir);
}

namespace {

panoptes::config::Scenario shortScenario(const std::string& extra_pose = "") {
  panoptes::config::Scenario s;
  const std::string text = R"(
    name: "short" seed: 3 duration_s: 2 fps: 10
    site { area_min_x: 0 area_min_y: 0 area_max_x: 4 area_max_y: 4 cameras { id: "a" } cameras { id: "b" } }
    camera_poses { camera: "a" position { x: -1 y: -1 z: 3 } look_at { x: 2 y: 2 z: 0 } width: 320 height: 240 }
    camera_poses { camera: "b" position { x: 5 y: 5 z: 3 } look_at { x: 2 y: 2 z: 0 } width: 320 height: 240
      )" + extra_pose + R"( }
    walkers { id: 1 waypoints { x: 0 y: 2 } waypoints { x: 4 y: 2 speed_mps: 2 } }
  )";
  if (!google::protobuf::TextFormat::ParseFromString(text, &s)) throw std::runtime_error("bad scenario");
  return s;
}

std::shared_ptr<const panoptes::sim::World> makeWorld(const panoptes::config::Scenario& s) {
  std::string error;
  auto w = panoptes::sim::World::create(s, &error);
  if (!w) throw std::runtime_error(error);
  return std::make_shared<const panoptes::sim::World>(std::move(*w));
}

}  // namespace

TEST(SourcesSynthetic, DeliversEveryFrameOnTheSimulatorClock) {
  const auto world = makeWorld(shortScenario());
  SyntheticSource::Options o;
  o.camera = 1;
  o.loop = false;
  o.start_ns = 1000 * kSecond;
  SyntheticSource src(world, o);
  cv::Mat expected;
  for (int k = 0; k < world->frameCount(); ++k) {
    ASSERT_TRUE(src.nextDueNs());
    EXPECT_EQ(*src.nextDueNs(), 1000 * kSecond + k * kSecond / 10);
    auto f = src.next(*src.nextDueNs());
    ASSERT_TRUE(f) << src.message();
    EXPECT_EQ(f->index, static_cast<std::uint64_t>(k));
    EXPECT_EQ(f->scenario_frame, k);
    EXPECT_EQ(f->capture_time_ns, 1000 * kSecond + k * kSecond / 10);
    world->render(1, k, expected);
    EXPECT_EQ(cv::norm(f->bgr, expected, cv::NORM_INF), 0.0) << "frame " << k;
  }
  EXPECT_FALSE(src.next(0));
  EXPECT_EQ(src.state(), SourceState::kEnded);
  EXPECT_EQ(src.delivered(), static_cast<std::uint64_t>(world->frameCount()));
}

// A node started 2 s after the scenario's start (or stalled that long)
// goes on at the frame due now, as a live camera would; a short lag is
// caught up frame by frame.
TEST(SourcesSynthetic, LateStartGoesOnAtTheFrameDueNow) {
  const auto world = makeWorld(shortScenario());
  SyntheticSource::Options o;
  o.camera = 0;
  o.loop = true;
  o.start_ns = 1000 * kSecond;
  SyntheticSource src(world, o);
  auto f = src.next(1000 * kSecond + 2050 * kSecond / 1000);
  ASSERT_TRUE(f) << src.message();
  EXPECT_EQ(f->index, 20u);
  EXPECT_EQ(f->capture_time_ns, 1000 * kSecond + 2 * kSecond);
  // 0.3 s behind: the next frames come one by one, none skipped.
  f = src.next(1000 * kSecond + 2400 * kSecond / 1000);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->index, 21u);
  f = src.next(1000 * kSecond + 2400 * kSecond / 1000);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->index, 22u);
}

TEST(SourcesSynthetic, FramesHeldByTheCallerAreNeverOverwritten) {
  const auto world = makeWorld(shortScenario());
  SyntheticSource src(world, {});
  auto first = src.next(0);
  ASSERT_TRUE(first);
  const cv::Mat copy = first->bgr.clone();
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(src.next(0));
  EXPECT_EQ(cv::norm(first->bgr, copy, cv::NORM_INF), 0.0);
}

// Rendered ahead (half a period before it is due), a frame is the very
// frame rendered when due; a frame a caller still holds is never drawn
// over; an outage or a skip after a stall leaves nothing stale behind.
TEST(SourcesSynthetic, FramesRenderedAheadAreTheFramesDue) {
  const auto world = makeWorld(shortScenario("outage_start_s: 0.5 outage_end_s: 1.0"));
  SyntheticSource::Options o;
  o.camera = 1;
  o.loop = false;
  o.start_ns = 1000 * kSecond;
  SyntheticSource src(world, o);
  ASSERT_TRUE(src.next(1000 * kSecond));  // frame 0: the clock is set
  cv::Mat expected;
  std::vector<cv::Mat> held;
  std::vector<int> got;
  for (int call = 0; call < 40 && !src.finished(); ++call) {
    const auto due = src.nextDueNs();
    ASSERT_TRUE(due);
    const auto at = src.prepareAtNs();
    ASSERT_TRUE(at) << "call " << call;
    EXPECT_EQ(*at, *due - kSecond / 20) << "half of the 0.1 s period ahead";
    src.prepare();
    EXPECT_FALSE(src.prepareAtNs()) << "once per frame";
    auto f = src.next(*due);
    if (!f) continue;  // the outage, or the end
    got.push_back(f->scenario_frame);
    world->render(1, f->scenario_frame, expected);
    EXPECT_EQ(cv::norm(f->bgr, expected, cv::NORM_INF), 0.0) << "frame " << f->scenario_frame;
    held.push_back(f->bgr);  // held: the next renders must go elsewhere
  }
  const std::vector<int> want = {1, 2, 3, 4, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19};
  EXPECT_EQ(got, want);
  for (std::size_t i = 0; i < held.size(); ++i) {
    world->render(1, got[i], expected);
    EXPECT_EQ(cv::norm(held[i], expected, cv::NORM_INF), 0.0) << "held frame " << got[i] << " was drawn over";
  }
  // Prepared, then a stall of 2 s: the frame due after it, not the prepared one.
  SyntheticSource late(world, [] {
    SyntheticSource::Options l;
    l.camera = 0;
    l.loop = true;
    l.start_ns = 0;
    return l;
  }());
  ASSERT_TRUE(late.next(0));
  late.prepare();
  auto f = late.next(2 * kSecond + kSecond / 100);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->index, 20u);
  world->render(0, f->scenario_frame, expected);
  EXPECT_EQ(cv::norm(f->bgr, expected, cv::NORM_INF), 0.0);
}

TEST(SourcesSynthetic, OutageIsSkippedAndReportedOffline) {
  const auto world = makeWorld(shortScenario("outage_start_s: 0.5 outage_end_s: 1.0"));
  SyntheticSource::Options o;
  o.camera = 1;
  o.loop = true;
  o.start_ns = 0;
  SyntheticSource src(world, o);
  std::vector<int> got;
  bool saw_offline = false;
  for (int call = 0; call < 30; ++call) {
    auto f = src.next(0);
    if (f) {
      got.push_back(f->scenario_frame);
    } else {
      EXPECT_EQ(src.state(), SourceState::kOffline);
      saw_offline = true;
    }
  }
  EXPECT_TRUE(saw_offline);
  // 10 fps: frames 5..9 (0.5 s to 1.0 s) are missing, one offline call
  // each; looping restarts at 0. 30 calls = 20 frames + 10 skipped.
  const std::vector<int> expected = {0, 1, 2, 3, 4, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 0, 1, 2, 3, 4};
  EXPECT_EQ(got, expected);
}

TEST(SourcesMakeSource, BuildsEachKindOrSaysWhy) {
  const fs::path dir = tempDir("make");
  writeVideo(dir, 3);
  panoptes::config::LoadedSite site;
  site.dir = dir;
  site.file = dir / "site.pbtxt";

  panoptes::config::Camera cam;
  cam.set_id("cam1");
  cam.mutable_file()->set_path("clip.avi");  // relative to the site file
  auto made = makeSource(cam, site);
  ASSERT_TRUE(made.ok()) << made.error;
  EXPECT_TRUE(made.source->next(0));

  cam.mutable_file()->set_path("missing.avi");
  made = makeSource(cam, site);
  EXPECT_FALSE(made.ok());
  EXPECT_NE(made.error.find("cam1"), std::string::npos) << made.error;
  EXPECT_NE(made.error.find((dir / "missing.avi").string()), std::string::npos) << made.error;

  cam.Clear();
  cam.set_id("cam3");
  cam.mutable_synthetic();  // the built-in standard scenario, camera cam3
  made = makeSource(cam, site);
  ASSERT_TRUE(made.ok()) << made.error;
  auto f = made.source->next(0);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->bgr.cols, 640);
  EXPECT_EQ(f->bgr.rows, 480);

  cam.set_id("cam9");
  made = makeSource(cam, site);
  EXPECT_FALSE(made.ok());
  EXPECT_NE(made.error.find("cam9"), std::string::npos) << made.error;

  cam.Clear();
  cam.set_id("nothing");
  made = makeSource(cam, site);
  EXPECT_FALSE(made.ok());
  EXPECT_NE(made.error.find("no source"), std::string::npos) << made.error;
  fs::remove_all(dir);
}

namespace panoptes::sources {
namespace {

TEST(SourcesCapture, CredentialsAreMaskedInEveryDescription) {
  EXPECT_EQ(maskCredentials("rtsp://bob:s3cret@127.0.0.1:8554/cam"), "rtsp://bob:***@127.0.0.1:8554/cam");
  EXPECT_EQ(maskCredentials("rtsp://bob:p@ss:w@127.0.0.1/cam"), "rtsp://bob:***@127.0.0.1/cam");
  EXPECT_EQ(maskCredentials("rtsp://bob@127.0.0.1/cam"), "rtsp://bob@127.0.0.1/cam");
  EXPECT_EQ(maskCredentials("rtsp://127.0.0.1:8554/a@b"), "rtsp://127.0.0.1:8554/a@b");
  EXPECT_EQ(maskCredentials("/dev/video0"), "/dev/video0");
  CaptureSource::Options o;
  o.url = "rtsp://bob:s3cret@127.0.0.1:9/none";
  o.read_timeout_s = 0.2;
  CaptureSource src(o);
  EXPECT_EQ(src.describe().find("s3cret"), std::string::npos) << src.describe();
  EXPECT_FALSE(src.next(0));
  EXPECT_EQ(src.state(), SourceState::kOffline);
  EXPECT_EQ(src.message().find("s3cret"), std::string::npos) << src.message();
  EXPECT_NE(src.message().find("bob:***@"), std::string::npos) << src.message();
}

TEST(SourcesCapture, FreezeDetectorNeedsTheSamePictureForItsTime) {
  FreezeDetector d(2.0, 0.05);
  cv::Mat a(240, 320, CV_8UC3, cv::Scalar(40, 80, 120));
  cv::Mat b = a.clone();
  cv::circle(b, cv::Point(100, 100), 10, cv::Scalar(255, 255, 255), -1);
  EXPECT_LT(d.update(a, 0), 0);  // the first frame has nothing to compare with
  EXPECT_DOUBLE_EQ(d.update(a, kSecond), 0.0);
  EXPECT_FALSE(d.frozen(2 * kSecond));  // the same since 1 s: 1 s < 2 s
  d.update(a, 3 * kSecond);
  EXPECT_TRUE(d.frozen(3 * kSecond));
  EXPECT_GT(d.update(b, 4 * kSecond), 0.05);  // a change thaws it at once
  EXPECT_FALSE(d.frozen(4 * kSecond));
  FreezeDetector off(0, 0.05);
  off.update(a, 0);
  off.update(a, 100 * kSecond);
  EXPECT_FALSE(off.frozen(100 * kSecond));
}

}  // namespace
}  // namespace panoptes::sources
