// The README's demo (deploy/run-local.sh) as a user runs it: the real script
// starting the real node processes, stopped by Ctrl-C (SIGINT to the
// script) or by the end of its video files, and what it leaves behind:
// the mosaic and map videos (read back with OpenCV) and the summary JSON.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "support/bus_fixture.hpp"
#include "support/process.hpp"

namespace panoptes {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using google::protobuf::Struct;
using google::protobuf::Value;

const std::string kScript = std::string(SOURCE_DIR) + "/deploy/run-local.sh";

std::string freshDir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("demo-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Processes other than `except` whose command line mentions `needle` (every
// process the demo starts names its output folder or the site in it).
std::vector<std::string> processesMentioning(const std::string& needle, pid_t except) {
  std::vector<std::string> found;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = std::stoi(name);
    if (pid == getpid() || pid == except) continue;
    std::string cmd = slurp(e.path() / "cmdline");
    std::string stat = slurp(e.path() / "stat");
    if (cmd.find(needle) == std::string::npos) continue;
    if (stat.find(") Z") != std::string::npos) continue;  // exited, not yet reaped
    for (char& c : cmd)
      if (c == '\0') c = ' ';
    found.push_back(name + ": " + cmd);
  }
  return found;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += "\n  " + x;
  return s;
}

std::optional<Struct> readJson(const fs::path& p) {
  Struct s;
  if (!google::protobuf::util::JsonStringToMessage(slurp(p), &s).ok()) return std::nullopt;
  return s;
}

// The value at a dotted path ("latency.capture_to_target_ms.p50"), or null.
const Value* at(const Struct& s, const std::string& path) {
  const Struct* cur = &s;
  std::size_t from = 0;
  while (true) {
    const auto dot = path.find('.', from);
    const std::string key = path.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
    auto it = cur->fields().find(key);
    if (it == cur->fields().end()) return nullptr;
    if (dot == std::string::npos) return &it->second;
    if (it->second.kind_case() != Value::kStructValue) return nullptr;
    cur = &it->second.struct_value();
    from = dot + 1;
  }
}

double number(const Struct& s, const std::string& path) {
  const Value* v = at(s, path);
  return v && v->kind_case() == Value::kNumberValue ? v->number_value() : -1e300;
}

struct Video {
  int frames = 0;
  cv::Size size;
};

// Opens with OpenCV and counts the frames it can decode.
Video readVideo(const fs::path& p) {
  Video v;
  cv::VideoCapture c(p.string());
  if (!c.isOpened()) return v;
  cv::Mat f;
  while (c.read(f) && !f.empty()) {
    if (v.size.empty()) v.size = f.size();
    ++v.frames;
  }
  return v;
}

std::vector<std::string> demoEnv() {
  // Our own domain; the script picks a partition of its own.
  return {"PANOPTES_DOMAIN=" + std::to_string(testing::testDomain())};
}

void expectCommonSummary(const Struct& s, const std::string& dir) {
  const Value* nodes = at(s, "nodes");
  ASSERT_TRUE(nodes && nodes->kind_case() == Value::kListValue) << "summary.json has no nodes list";
  EXPECT_EQ(nodes->list_value().values_size(), 10) << "nodes seen by the recorder";
  for (const auto& n : nodes->list_value().values()) {
    const double cpu = number(n.struct_value(), "cpu_percent_mean");
    EXPECT_GE(cpu, 0.0);
    EXPECT_LT(cpu, 200.0) << "CPU per node is % of one core, this machine has two";
  }
  const Value* trackers = at(s, "trackers");
  ASSERT_TRUE(trackers && trackers->kind_case() == Value::kListValue);
  EXPECT_EQ(trackers->list_value().values_size(), 4);
  for (const auto& t : trackers->list_value().values())
    EXPECT_GT(number(t.struct_value(), "frames_received"), 0) << "a tracker got no frame; logs in " << dir;
  // Latency from capture to a listener: positive, ordered, and shorter than
  // the run itself (more means the measurement is wrong: clocks mixed up,
  // ns taken for ms). Whether it is fast enough is bench/e2e's question: a
  // shared, loaded machine makes it seconds.
  const double p50 = number(s, "latency.capture_to_target_ms.p50");
  const double p99 = number(s, "latency.capture_to_target_ms.p99");
  EXPECT_GT(number(s, "latency.capture_to_target_ms.count"), 30);
  EXPECT_GT(p50, 0.0);
  EXPECT_GE(p99, p50);
  EXPECT_LT(p99, 1000.0 * number(s, "targets.duration_s"));
  EXPECT_GT(number(s, "targets.steps"), 30) << "fusion steps recorded";
}

// Ctrl-C in the middle of the standard scenario: every process the demo
// started is gone within a few seconds, and the script still writes the
// mosaic, the map and the summary of what ran, with the ground truth.
TEST(Demo, CtrlCStopsEveryProcessAndTheReportIsStillWritten) {
  const std::string dir = freshDir("ctrlc");
  testing::Process script({"/bin/bash", kScript, "--build-dir", BUILD_DIR, "--out", dir, "--seconds", "90"}, demoEnv(),
                          dir + "/script.log");
  // Run until fusion has published ~14 s of steps (the nodes' start-up is
  // slower on a loaded machine; the bound keeps the test within its timeout).
  // The report counts an expected event only when the run lasted 3 s past it
  // (the alarm's matching window): the zone entries at 9.3 s need 12.3 s.
  auto steps = [&] {
    std::ifstream in(dir + "/record.jsonl");
    std::string line;
    int n = 0;
    while (std::getline(in, line)) n += line.rfind("{\"targets3d\"", 0) == 0;
    return n;
  };
  const bool ran = testing::waitUntil(
      [&] { return !script.running() || steps() >= 210; }, 90s);
  ASSERT_TRUE(script.running()) << "the demo ended early:\n" << slurp(dir + "/script.log");
  ASSERT_TRUE(ran) << "fewer than 210 fusion steps after 90 s:\n" << slurp(dir + "/script.log");
  const auto before = processesMentioning(dir, script.pid());
  ASSERT_GE(before.size(), 12u) << "4 cameras, 4 trackers, fusion, alarm, monitor, recorder:" << join(before);

  script.signal(SIGINT);
  const auto t0 = std::chrono::steady_clock::now();
  // The nodes exit within about a second of SIGTERM; the script kills what
  // is left after 5 s, so 8 s is the bound of a working script.
  const bool gone = testing::waitUntil([&] { return processesMentioning(dir, script.pid()).empty(); }, 8s);
  const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(gone) << "still running 8 s after SIGINT:" << join(processesMentioning(dir, script.pid()));
  std::printf("demo: every process stopped %.2f s after SIGINT\n", stop_s);
  const auto code = script.wait(90s);
  ASSERT_TRUE(code.has_value()) << "the script did not finish the report within 90 s";
  EXPECT_EQ(*code, 0);
  const std::string log = slurp(dir + "/script.log");
  EXPECT_NE(log.find("==> interrupted"), std::string::npos) << log;
  EXPECT_EQ(log.find("did not stop within"), std::string::npos) << "a node had to be killed:\n" << log;
  EXPECT_TRUE(processesMentioning(dir, 0).empty()) << "strays after the script ended";

  const Video mosaic = readVideo(dir + "/mosaic.avi");
  EXPECT_GT(mosaic.frames, 60) << "mosaic.avi";
  EXPECT_EQ(mosaic.size, cv::Size(1280, 960)) << "four 640x480 cameras in a 2x2 mosaic";
  const Video map = readVideo(dir + "/map.avi");
  EXPECT_GT(map.frames, 60) << "map.avi";

  auto summary = readJson(dir + "/summary.json");
  ASSERT_TRUE(summary) << "summary.json does not parse:\n" << slurp(dir + "/summary.json");
  const Struct& s = *summary;
  EXPECT_EQ(map.size, cv::Size(static_cast<int>(number(s, "videos.map.width")), static_cast<int>(number(s, "videos.map.height"))));
  EXPECT_EQ(mosaic.frames, static_cast<int>(number(s, "videos.mosaic.frames")));
  ASSERT_TRUE(at(s, "ground_truth") && at(s, "ground_truth")->bool_value()) << "the standard scenario has a ground truth";
  expectCommonSummary(s, dir);
  // Accuracy against the ground truth: present and consistent. tests/e2e
  // holds the accuracy thresholds; here what must fail is a ground truth
  // misaligned in time or space, whose chance matches within 0.5 m would
  // have an RMSE near 0.35 m (uniform in the disc) instead of the ~0.2 m
  // measured; a loaded machine lowers recall, not the RMSE of matches.
  EXPECT_GT(number(s, "accuracy.steps"), 100);
  EXPECT_GT(number(s, "accuracy.recall"), 0.0);
  EXPECT_LE(number(s, "accuracy.recall"), 1.0);
  EXPECT_GT(number(s, "accuracy.rmse_m"), 0.0);
  EXPECT_LT(number(s, "accuracy.rmse_m"), 0.3);
  EXPECT_GE(number(s, "accuracy.walkers_found"), 1);
  // The first expected events (gate crossing at 7.9 s, restricted zone at 9.3 s).
  const double events = number(s, "alarms.expected.events");
  EXPECT_GE(events, 2);
  EXPECT_EQ(number(s, "alarms.expected.matched") + number(s, "alarms.expected.missed"), events);
  EXPECT_TRUE(fs::exists(dir + "/summary.txt"));
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);  // ~100 MB of video; kept when a check failed
}

// A site of real video files (written by panoptes_dataset): the demo runs on
// it, stops by itself at the end of the files, and its summary leaves out
// the ground-truth parts. Then the report is written again with one camera's
// video missing and another's cut short: notes, not a crash.
TEST(Demo, RunsOnVideoFilesAndCopesWithMissingOrTruncatedVideos) {
  const std::string dir = freshDir("files");
  {
    testing::Process data({std::string(BIN_DIR) + "/panoptes_dataset", "--standard", "--out", dir + "/data", "--seconds", "8"},
                          {}, dir + "/dataset.log");
    ASSERT_EQ(data.wait(120s), 0) << slurp(dir + "/dataset.log");
  }
  ASSERT_TRUE(fs::exists(dir + "/data/cam1/video.avi"));
  const std::string site = dir + "/data/site.pbtxt";
  testing::Process script({"/bin/bash", kScript, "--build-dir", BUILD_DIR, "--out", dir + "/run", "--config", site},
                          demoEnv(), dir + "/script.log");
  const auto code = script.wait(100s);
  ASSERT_TRUE(code.has_value()) << "the demo did not stop at the end of its files:\n" << slurp(dir + "/script.log");
  EXPECT_EQ(*code, 0) << slurp(dir + "/script.log");
  const std::string log = slurp(dir + "/script.log");
  EXPECT_NE(log.find("every camera reached the end of its source"), std::string::npos) << log;
  EXPECT_TRUE(processesMentioning(dir, 0).empty()) << "strays after the script ended";

  auto summary = readJson(dir + "/run/summary.json");
  ASSERT_TRUE(summary) << slurp(dir + "/run/summary.json");
  const Struct& s = *summary;
  ASSERT_TRUE(at(s, "ground_truth"));
  EXPECT_FALSE(at(s, "ground_truth")->bool_value()) << "file sources have no ground truth here";
  ASSERT_TRUE(at(s, "accuracy"));
  EXPECT_EQ(at(s, "accuracy")->kind_case(), Value::kNullValue);
  EXPECT_EQ(at(s, "alarms.expected"), nullptr);
  expectCommonSummary(s, dir);
  const Video mosaic = readVideo(dir + "/run/mosaic.avi");
  EXPECT_GT(mosaic.frames, 30);
  EXPECT_EQ(mosaic.size, cv::Size(1280, 960));
  EXPECT_GT(readVideo(dir + "/run/map.avi").frames, 30);

  // The shortest camera video gone, the next shortest cut to a third; the
  // longest stays and sets the mosaic's length.
  std::vector<std::pair<int, std::string>> by_length;
  for (const std::string cam : {"cam1", "cam2", "cam3", "cam4"})
    by_length.emplace_back(readVideo(dir + "/run/" + cam + ".annotated.avi").frames, cam);
  std::sort(by_length.begin(), by_length.end());
  const std::string gone = by_length[0].second, cut_short = by_length[1].second;
  fs::remove(dir + "/run/" + gone + ".annotated.avi");
  const std::string cut_file = dir + "/run/" + cut_short + ".annotated.avi";
  fs::resize_file(cut_file, fs::file_size(cut_file) / 3);
  {
    testing::Process again({std::string(BIN_DIR) + "/panoptes_report", "write", "--run", dir + "/run", "--config", site}, {},
                           dir + "/report.log");
    ASSERT_EQ(again.wait(60s), 0) << slurp(dir + "/report.log");
  }
  const std::string text = slurp(dir + "/run/summary.txt");
  EXPECT_NE(text.find("camera '" + gone + "': no video"), std::string::npos) << text;
  EXPECT_NE(text.find("camera '" + cut_short + "'"), std::string::npos) << text;
  const Video cut = readVideo(dir + "/run/mosaic.avi");
  EXPECT_EQ(cut.frames, mosaic.frames) << "the longest camera video sets the mosaic's length";
  EXPECT_EQ(cut.size, cv::Size(1280, 960));
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace panoptes
