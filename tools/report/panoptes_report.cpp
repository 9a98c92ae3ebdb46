// panoptes_report: the demo's recorder and its report (report.hpp).
//
//   panoptes_report record --out FILE [--seconds S] [DDS flags]
//   panoptes_report write --run DIR --config SITE [--no-videos] [--annotated]
//   panoptes_report annotate --run DIR --config SITE [--camera ID]
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>

#include "panoptes/bus/typed.hpp"
#include "panoptes/common/logging.hpp"
#include "panoptes/common/node.hpp"
#include "panoptes/common/time.hpp"
#include "report.hpp"

namespace panoptes {
namespace {

constexpr const char* kUsage =
    "Usage: panoptes_report COMMAND ...\n\n"
    "  record --out FILE [--seconds S]   listen on the bus and write the times of every Targets3D and\n"
    "                                    Alarm and every NodeStatus to FILE (JSON lines) until SIGINT/SIGTERM\n"
    "  write --run DIR --config SITE     from a run folder (deploy/run-local.sh --out DIR): mosaic.avi,\n"
    "        [--no-videos] [--annotated] map.avi, summary.txt and summary.json (--annotated: and each\n"
    "                                    camera's annotated video)\n"
    "  annotate --run DIR --config SITE  each camera's annotated video, <camera>.annotated.avi, drawn\n"
    "        [--camera ID]               from its recording <camera>.rec (tracker_node --record)\n\n"
    "Each command takes --help.\n";

// A JSON string's content (ids come from site files: keep them valid JSON).
std::string escaped(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    o += c;
  }
  return o;
}

int record(int argc, char** argv) {
  Flags flags("panoptes_report record", "Record the times of every Targets3D and Alarm and every NodeStatus.");
  addDdsFlags(flags);
  flags.option("out", "FILE", "where to write (JSON lines)")
      .option("config", "SITE", "site file, for its dds section (on a secured site: joins as the operator)")
      .option("seconds", "S", "stop after S seconds (0: at SIGINT/SIGTERM)", "0")
      .option("log-level", "LEVEL", "log level", "warn");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  auto seconds = flags.getDouble("seconds", std::cerr);
  if (!seconds || flags.get("out").empty()) {
    if (seconds) std::cerr << "panoptes_report record: --out FILE is required\n";
    return 2;
  }
  ShutdownSignal& stop = ShutdownSignal::install();
  logging::init("panoptes_report", logging::parseLevel(flags.get("log-level")));
  std::ofstream out(flags.get("out"));
  if (!out) {
    std::cerr << "panoptes_report record: cannot write '" << flags.get("out") << "'\n";
    return 2;
  }
  std::optional<config::LoadedSite> site;
  if (flags.isSet("config")) site = config::loadSiteOrThrow(flags.get("config"));
  bus::ParticipantOptions o = participantOptions(flags, site ? &*site : nullptr);
  o.name = "panoptes-report";
  auto participant = bus::Participant::open(o);
  std::mutex mutex;
  auto times = [](const bus::SampleInfo& i) {
    return "\"stamp_ns\":\"" + std::to_string(i.stamp_ns) + "\",\"sent_ns\":\"" + std::to_string(i.sent_ns) +
           "\",\"receive_ns\":\"" + std::to_string(i.receive_ns) + "\"";
  };
  auto write = [&](const std::string& line) {
    std::lock_guard lock(mutex);
    out << line << '\n' << std::flush;  // a kill loses at most the line being written
  };
  google::protobuf::util::JsonPrintOptions jopt;
  jopt.preserve_proto_field_names = true;
  bus::Subscriber<msg::Targets3D> targets(*participant, bus::Topic::Targets3D, [&](bus::Sample<msg::Targets3D>&& s) {
    write("{\"topic\":\"targets3d\"," + times(s.info) + ",\"step\":" + std::to_string(s.msg.step()) +
          ",\"targets\":" + std::to_string(s.msg.targets_size()) + "}");
  });
  bus::Subscriber<msg::Alarm> alarms(*participant, bus::Topic::Alarms, [&](bus::Sample<msg::Alarm>&& s) {
    write("{\"topic\":\"alarms\"," + times(s.info) + ",\"state\":\"" + msg::AlarmState_Name(s.msg.state()) +
          "\",\"rule_id\":\"" + escaped(s.msg.rule_id()) + "\",\"alarm_id\":\"" + escaped(s.msg.alarm_id()) + "\"}");
  });
  bus::Subscriber<msg::NodeStatus> status(*participant, bus::Topic::Status, [&](bus::Sample<msg::NodeStatus>&& s) {
    std::string json;
    (void)google::protobuf::util::MessageToJsonString(s.msg, &json, jopt);
    write("{\"topic\":\"status\"," + times(s.info) + ",\"msg\":" + json + "}");
  });
  if (*seconds > 0) stop.waitFor(std::chrono::milliseconds(static_cast<long long>(*seconds * 1000)));
  else stop.wait();
  return 0;
}

// --run and --config of `command`, checked; empty (told on stderr) when wrong.
std::filesystem::path runFolder(const Flags& flags, const std::string& command) {
  if (flags.get("run").empty() || flags.get("config").empty()) {
    std::cerr << "panoptes_report " << command << ": --run DIR and --config SITE are required\n";
    return {};
  }
  const std::filesystem::path dir = flags.get("run");
  if (!std::filesystem::is_directory(dir)) {
    std::cerr << "panoptes_report " << command << ": --run: '" << dir.string() << "' is not a folder\n";
    return {};
  }
  return dir;
}

// Annotated videos drawn from the recordings of a run: exit 0 when every
// camera asked for (all with a recording when none is named) was written.
int annotate(int argc, char** argv) {
  Flags flags("panoptes_report annotate",
              "Each camera's annotated video (boxes, ids, methods, paths), drawn from its recording.");
  flags.option("run", "DIR", "the run folder (<camera>.rec of each camera)")
      .option("config", "SITE", "the site file the run used")
      .option("camera", "ID", "only this camera (default: every camera of the site with a recording)");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  const std::filesystem::path dir = runFolder(flags, "annotate");
  if (dir.empty()) return 2;
  report::Run run = report::loadRun(dir, flags.get("config"));
  std::vector<std::string> cameras;
  if (const std::string only = flags.get("camera"); !only.empty()) {
    if (std::find(run.cameras.begin(), run.cameras.end(), only) == run.cameras.end()) {
      std::cerr << "panoptes_report annotate: --camera: '" << only << "' is not an enabled camera of "
                << flags.get("config") << "\n";
      return 2;
    }
    cameras.push_back(only);
  } else {
    for (const auto& c : run.cameras)
      if (std::filesystem::exists(report::recordingPath(run, c))) cameras.push_back(c);
    if (cameras.empty()) {
      std::cerr << "panoptes_report annotate: no recording (<camera>.rec) in " << dir.string() << "\n";
      return 1;
    }
  }
  int failed = 0;
  for (const auto& c : cameras) {
    const auto info = report::writeAnnotated(run, c, report::annotatedPath(run, c));
    if (info) std::cout << info->path << ": " << info->frames << " frame(s), " << info->width << "x" << info->height << "\n";
    else ++failed;
  }
  for (const auto& n : run.notes)
    if (n.rfind("annotate:", 0) == 0) std::cout << n << "\n";
  return failed == 0 ? 0 : 1;
}

int write(int argc, char** argv) {
  Flags flags("panoptes_report write", "Mosaic and map videos and the summary of a run folder.");
  flags.option("run", "DIR", "the run folder (record.jsonl, timing.jsonl, <camera>.rec or <camera>.annotated.avi)")
      .option("config", "SITE", "the site file the run used")
      .flag("no-videos", "write only the summary")
      .flag("annotated", "also write each camera's annotated video, <camera>.annotated.avi, from its recording");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  const std::filesystem::path dir = runFolder(flags, "write");
  if (dir.empty()) return 2;
  report::Run run = report::loadRun(dir, flags.get("config"));
  std::optional<report::VideoInfo> mosaic, map;
  if (!flags.isSet("no-videos")) {
    mosaic = report::writeMosaic(run, dir / "mosaic.avi", flags.isSet("annotated"));
    map = report::writeMap(run, dir / "map.avi");
  }
  std::cout << report::writeSummary(run, mosaic, map) << std::flush;
  return 0;
}

}  // namespace
}  // namespace panoptes

int main(int argc, char** argv) {
  using namespace panoptes;
  const std::string cmd = argc > 1 ? argv[1] : "";
  try {
    if (cmd == "record") return record(argc - 1, argv + 1);
    if (cmd == "write") return write(argc - 1, argv + 1);
    if (cmd == "annotate") return annotate(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::cerr << "panoptes_report " << cmd << ": " << e.what() << "\n";
    return 1;
  }
  if (cmd == "--help" || cmd == "-h") {
    std::cout << kUsage;
    return 0;
  }
  std::cerr << (cmd.empty() ? "" : "panoptes_report: unknown command '" + cmd + "'\n\n") << kUsage;
  return 2;
}
