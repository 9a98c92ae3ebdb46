// The README's demo (deploy/run-local.sh) as a user runs it: the real script
// starting the real node processes, stopped by Ctrl-C (SIGINT to the
// script's process group, as a terminal sends it) or by the end of its
// video files, and what it leaves behind: the mosaic and map videos (read
// back with OpenCV) and the summary JSON, with the figures the demo reaches
// on the standard scenario (expectStandardFigures).
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "panoptes/common/recording.hpp"
#include "support/bus_fixture.hpp"
#include "support/files.hpp"
#include "support/process.hpp"

namespace panoptes {
namespace {

namespace fs = std::filesystem;
using testing::slurp;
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

// Processes other than `except` whose command line mentions `needle` (every
// process the demo starts names its output folder or the site in it), but
// not `unless` when given.
std::vector<std::string> processesMentioning(const std::string& needle, pid_t except, const std::string& unless = "") {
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
    if (!unless.empty() && cmd.find(unless) != std::string::npos) continue;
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

// A whole number at `path`, or -1 when it is missing or not one (a cast of
// number()'s -1e300 to int would be undefined).
int integer(const Struct& s, const std::string& path) {
  const double x = number(s, path);
  return x >= 0 && x < 1e9 && x == std::floor(x) ? static_cast<int>(x) : -1;
}

// The first number after `key` in `text` (a text-format or JSON field), or -1.
long long numberAfter(const std::string& text, const std::string& key, std::size_t from = 0) {
  const auto at = text.find(key, from);
  if (at == std::string::npos) return -1;
  const auto digits = text.find_first_of("0123456789", at + key.size());
  if (digits == std::string::npos || digits > at + key.size() + 3) return -1;
  return std::stoll(text.substr(digits, 19));
}

// How far into the scenario the demo's fusion has stepped: the time of the
// last 3-D step in record.jsonl (read from its last 16 KiB) from the site's
// synthetic start time; -1 before the first step.
double scenarioSecondsRecorded(const std::string& dir) {
  static const std::string kStep = "{\"targets3d\":{\"time_ns\":";
  const long long start = numberAfter(slurp(dir + "/site.pbtxt"), "start_time_ns:");
  std::ifstream in(dir + "/record.jsonl", std::ios::ate);
  if (start <= 0 || !in) return -1;
  const std::streamoff size = in.tellg();
  in.seekg(std::max<std::streamoff>(0, size - 16384));
  const std::string tail((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto last = tail.rfind(kStep);
  if (last == std::string::npos) return -1;
  const long long t = numberAfter(tail, kStep, last);
  return t > 0 ? static_cast<double>(t - start) * 1e-9 : -1;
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
  // Four cameras and their trackers, fusion, alarms and the console (on a
  // free port: the two demo tests may run side by side).
  EXPECT_EQ(nodes->list_value().values_size(), 11) << "nodes seen by the recorder";
  for (const auto& n : nodes->list_value().values()) {
    const double cpu = number(n.struct_value(), "cpu_percent_mean");
    EXPECT_GE(cpu, 0.0);
    EXPECT_LT(cpu, 200.0) << "CPU per node is % of one core, this machine has two";
    // Its last status was STOPPING: it stopped on the script's SIGTERM, or
    // at the end of its source, and the recorder was still listening.
    const Value* clean = at(n.struct_value(), "stopped_cleanly");
    const Value* id = at(n.struct_value(), "id");
    EXPECT_TRUE(clean && clean->bool_value()) << (id ? id->string_value() : "a node") << " did not stop cleanly";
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

// The demo is stopped this far into the standard scenario (below).
constexpr double kStopAtS = 35.0;

// The figures the demo reaches on the standard scenario up to kStopAtS, in
// its summary.json: 3-D accuracy (eval::scoreTargets through
// panoptes_report; after its 2 s warm-up), the expected events matched,
// frames dropped by the trackers.
//
// Measured in 10 runs of this test on a shared 2-core machine at load 6-14
// (for comparison, one whole 60 s run of the demo: RMSE 0.101 m, MODA
// 0.885, recall 0.952, 8 of 8 events, 18 of 3269 frames dropped):
//   6 runs: steps 460-497, RMSE 0.107-0.146 m, MODA 0.78-0.88 (precision
//   0.85-0.92), recall 0.95-0.97, 8 of 8 walkers found (where printed),
//   6 of 6 events matched, no extra alarm, 0-25 of ~1950 frames dropped
//   (0-1.3 %);
//   4 runs beside other engineers' test runs (trackers' processing p99 up
//   to 600 ms, 6-9 identity switches): steps 382-477, RMSE 0.108-0.171 m,
//   MODA 0.684-0.756, recall 0.828-0.860, 7 or 8 of 8 walkers, 4 or 5 of
//   6 events (the runner's two missed: walker 6, lost or its speed alarm
//   late), up to 1 extra alarm, 1.6-10 % of frames dropped (10 % at load
//   10-14).
// Tolerances: load costs recall, precision, identities (a tracker that
// lags loses the runner) and frames, and raises RMSE a little; the bounds
// take the worst run with room, and still fail a broken stage (no or few
// targets, a wrong calibration, vendors not talking, no alarms, trackers
// that cannot keep up: at half speed they drop half the frames). A
// Hungarian matching in eval::scoreTargets instead of the greedy one can
// only add matches: recall and MODA rise a little, RMSE may rise a little
// (a match a little farther away), so its bound has room upward.
//   RMSE < 0.22 m (a ground truth misaligned in time or space gives chance
//   matches near 0.35 m), MODA > 0.55, recall > 0.70, at most one walker
//   never found; the 6 events, at most 2 missed (one walker's two) and at
//   most 2 extra alarms (an identity switch re-raises one;
//   tests/e2e/fault_test.cpp saw one); at most 20 % of the frames dropped
//   or lost; over 300 steps scored (fusion up by 15 s of the scenario).
void expectStandardFigures(const Struct& s, const std::string& dir) {
  const double rmse = number(s, "accuracy.rmse_m"), moda = number(s, "accuracy.moda");
  const double recall = number(s, "accuracy.recall"), precision = number(s, "accuracy.precision");
  const int events = integer(s, "alarms.expected.events"), matched = integer(s, "alarms.expected.matched");
  const int missed = integer(s, "alarms.expected.missed"), extra = integer(s, "alarms.expected.extra");
  const int dropped = integer(s, "frames_dropped_total");
  int received = 0;
  if (const Value* t = at(s, "trackers"))
    for (const auto& v : t->list_value().values()) received += std::max(0, integer(v.struct_value(), "frames_received"));
  std::printf("demo figures: %d steps, RMSE %.3f m, MODA %.3f, recall %.3f, precision %.3f, %d of %d walkers; events "
              "%d: %d matched, %d missed, %d extra; frames %d received, %d dropped or lost\n",
              integer(s, "accuracy.steps"), rmse, moda, recall, precision, integer(s, "accuracy.walkers_found"),
              integer(s, "accuracy.walkers_present"), events, matched, missed, extra, received, dropped);
  EXPECT_GT(integer(s, "accuracy.steps"), 300) << "fusion steps scored; logs in " << dir;
  EXPECT_GT(rmse, 0.0);
  EXPECT_LT(rmse, 0.22);
  EXPECT_GT(moda, 0.55);
  EXPECT_GT(recall, 0.70);
  EXPECT_LE(recall, 1.0);
  EXPECT_GT(integer(s, "accuracy.walkers_present"), 0);
  EXPECT_GE(integer(s, "accuracy.walkers_found"), integer(s, "accuracy.walkers_present") - 1);
  EXPECT_EQ(events, 6) << "the expected events up to the loitering at 31.7 s";
  EXPECT_EQ(matched + missed, events);
  EXPECT_GE(matched, events - 2);
  EXPECT_GE(extra, 0);
  EXPECT_LE(extra, 2);
  EXPECT_GE(dropped, 0);
  EXPECT_GT(received, 0);
  EXPECT_LE(dropped, received / 5) << "frames dropped or lost by the trackers; logs in " << dir;
}

// Ctrl-C in the middle of the standard scenario: every process the demo
// started is gone within a few seconds, and the script still writes the
// mosaic, the map and the summary of what ran, with the ground truth and
// the figures the demo reaches up to there (expectStandardFigures).
TEST(Demo, CtrlCStopsEveryProcessAndTheReportIsStillWritten) {
  const std::string dir = freshDir("ctrlc");
  // In a process group of its own, so that a test that fails midway kills
  // all it started.
  testing::Process script({"/bin/bash", kScript, "--build-dir", BUILD_DIR, "--out", dir, "--seconds", "90", "--console-port", "0"}, demoEnv(),
                          dir + "/script.log", true);
  // Run until fusion has stepped to kStopAtS of the scenario (the bound
  // keeps the test within its timeout on a slow machine). The report counts
  // an expected event only when the run lasted 3 s past it (the alarm's
  // matching window): by 35 s, six of the scenario's eight (up to the
  // loitering at 31.7 s; the next is at 40.5 s).
  const bool ran = testing::waitUntil(
      [&] { return !script.running() || scenarioSecondsRecorded(dir) >= kStopAtS; }, 75s, 200ms);
  ASSERT_TRUE(script.running()) << "the demo ended early:\n" << slurp(dir + "/script.log");
  ASSERT_TRUE(ran) << "fusion had not stepped to " << kStopAtS << " s of the scenario after 75 s (at "
                   << scenarioSecondsRecorded(dir) << " s):\n" << slurp(dir + "/script.log");
  const auto before = processesMentioning(dir, script.pid());
  ASSERT_GE(before.size(), 12u) << "4 cameras, 4 trackers, fusion, alarm, monitor, recorder:" << join(before);

  // Ctrl-C: SIGINT to the script, again until it says it was interrupted.
  // bash drops a SIGINT that comes while it waits for a foreground command
  // that does not die of it (a `cut` or `date` of its loop): no trap runs.
  // A terminal sends it to its whole foreground group, those commands too;
  // the test does not, for the group also holds the nodes, which take a
  // SIGINT although it is ignored in a script's background commands (they
  // take it by sigwait, with it blocked), and the script's SIGTERM after it
  // is then a second signal: they exit without their last status.
  const auto t0 = std::chrono::steady_clock::now();
  auto interrupted = [&] { return slurp(dir + "/script.log").find("==> interrupted") != std::string::npos; };
  script.signal(SIGINT);
  for (int i = 0; i < 10 && !testing::waitUntil(interrupted, 300ms, 50ms); ++i) script.signal(SIGINT);
  // The nodes exit within about a second of SIGTERM; the script kills what
  // is left after 5 s, so 8 s is the bound of a working script. Then it
  // writes the report (panoptes_report write, tens of seconds of video).
  const std::string kReport = "panoptes_report write";
  const bool gone = testing::waitUntil([&] { return processesMentioning(dir, script.pid(), kReport).empty(); }, 8s);
  const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(gone) << "still running 8 s after SIGINT:" << join(processesMentioning(dir, script.pid(), kReport));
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
  EXPECT_EQ(map.size, cv::Size(integer(s, "videos.map.width"), integer(s, "videos.map.height")));
  EXPECT_EQ(mosaic.frames, integer(s, "videos.mosaic.frames"));
  ASSERT_TRUE(at(s, "ground_truth") && at(s, "ground_truth")->bool_value()) << "the standard scenario has a ground truth";
  ASSERT_NO_FATAL_FAILURE(expectCommonSummary(s, dir));
  expectStandardFigures(s, dir);
  EXPECT_TRUE(fs::exists(dir + "/summary.txt"));
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);  // ~100 MB of video; kept when a check failed
}

// `--secure`: the built-in site secured with DDS-Security, its certificates
// provisioned by the script, every process on Cyclone DDS with its own
// identity. It stops by itself after --seconds 42 (the scenario's first
// ~38 s: the six events up to the loitering at 31.7 s, 3 s of matching
// window after it, and not the next at 40.5 s) with the standard figures.
TEST(Demo, SecuredRunsWithTheStandardFigures) {
  const std::string dir = freshDir("secure");
  testing::Process script({"/bin/bash", kScript, "--build-dir", BUILD_DIR, "--out", dir, "--secure", "--seconds", "42",
                           "--no-videos", "--console-port", "0"},
                          demoEnv(), dir + "/script.log", true);
  const auto code = script.wait(150s);
  ASSERT_TRUE(code.has_value()) << "the secured demo did not stop after its 42 s:\n" << slurp(dir + "/script.log");
  EXPECT_EQ(*code, 0) << slurp(dir + "/script.log");
  const std::string log = slurp(dir + "/script.log");
  EXPECT_NE(log.find("==> secured: DDS-Security"), std::string::npos) << log;
  EXPECT_EQ(log.find("did not stop within"), std::string::npos) << "a node had to be killed:\n" << log;
  EXPECT_TRUE(processesMentioning(dir, 0).empty()) << "strays after the script ended";
  const std::string site = slurp(dir + "/site.pbtxt");
  EXPECT_NE(site.find("security_dir: \"security\""), std::string::npos) << "the site the demo ran names no security folder";
  for (const std::string id : {"camera-cam1", "tracker-cam4", "fusion", "alarm", "console", "operator"})
    EXPECT_TRUE(fs::exists(dir + "/security/" + id + "/cert.pem")) << "no certificate for " << id;

  auto summary = readJson(dir + "/summary.json");
  ASSERT_TRUE(summary) << "summary.json does not parse:\n" << slurp(dir + "/summary.json");
  const Struct& s = *summary;
  ASSERT_NO_FATAL_FAILURE(expectCommonSummary(s, dir));
  for (const auto& n : at(s, "nodes")->list_value().values()) {
    const Value* vendor = at(n.struct_value(), "vendor");
    EXPECT_TRUE(vendor && vendor->string_value() == "cyclonedds") << "a secured site is single-vendor";
  }
  expectStandardFigures(s, dir);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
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
  testing::Process script({"/bin/bash", kScript, "--build-dir", BUILD_DIR, "--out", dir + "/run", "--config", site,
                           "--console-port", "0"},
                          demoEnv(), dir + "/script.log", true);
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
  ASSERT_NO_FATAL_FAILURE(expectCommonSummary(s, dir));
  const Video mosaic = readVideo(dir + "/run/mosaic.avi");
  EXPECT_GT(mosaic.frames, 30);
  EXPECT_EQ(mosaic.size, cv::Size(1280, 960));
  EXPECT_GT(readVideo(dir + "/run/map.avi").frames, 30);

  // The trackers recorded each camera (--record): the annotated video of
  // one, drawn from its recording afterwards, has a frame per record.
  std::vector<std::pair<int, std::string>> by_length;
  for (const std::string cam : {"cam1", "cam2", "cam3", "cam4"}) {
    std::string error;
    auto reader = RecordingReader::open(dir + "/run/" + cam + ".rec", &error);
    ASSERT_TRUE(reader) << error;
    EXPECT_EQ(reader->cameraId(), cam);
    int n = 0;
    while (reader->next()) ++n;
    EXPECT_EQ(reader->problems(), "") << cam;
    EXPECT_GT(n, 30) << cam;
    by_length.emplace_back(n, cam);
  }
  std::sort(by_length.begin(), by_length.end());
  {
    const std::string cam = by_length.back().second;
    testing::Process annotate({std::string(BIN_DIR) + "/panoptes_report", "annotate", "--run", dir + "/run", "--config",
                               site, "--camera", cam},
                              {}, dir + "/annotate.log");
    ASSERT_EQ(annotate.wait(60s), 0) << slurp(dir + "/annotate.log");
    const Video v = readVideo(dir + "/run/" + cam + ".annotated.avi");
    EXPECT_EQ(v.frames, by_length.back().first) << slurp(dir + "/annotate.log");
    EXPECT_EQ(v.size, cv::Size(640, 480));
  }

  // The shortest recording gone, the next shortest cut to a third (a
  // killed tracker); the longest stays and sets the mosaic's length.
  const std::string gone = by_length[0].second, cut_short = by_length[1].second;
  fs::remove(dir + "/run/" + gone + ".rec");
  const std::string cut_file = dir + "/run/" + cut_short + ".rec";
  std::error_code ec;
  const auto cut_size = fs::file_size(cut_file, ec);
  ASSERT_FALSE(ec) << cut_file << ": " << ec.message();
  fs::resize_file(cut_file, cut_size / 3, ec);
  ASSERT_FALSE(ec) << cut_file << ": " << ec.message();
  {
    testing::Process again({std::string(BIN_DIR) + "/panoptes_report", "write", "--run", dir + "/run", "--config", site}, {},
                           dir + "/report.log");
    ASSERT_EQ(again.wait(60s), 0) << slurp(dir + "/report.log");
  }
  const std::string text = slurp(dir + "/run/summary.txt");
  EXPECT_NE(text.find("camera '" + gone + "': no recording"), std::string::npos) << text;
  EXPECT_NE(text.find("camera '" + cut_short + "': cut short"), std::string::npos) << text;
  const Video cut = readVideo(dir + "/run/mosaic.avi");
  EXPECT_EQ(cut.frames, mosaic.frames) << "the longest camera recording sets the mosaic's length";
  EXPECT_EQ(cut.size, cv::Size(1280, 960));
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace panoptes
