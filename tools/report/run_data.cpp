// Reading a run folder back: record.jsonl, timing.jsonl, the site and, when
// the cameras render a synthetic scenario, its ground truth.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <cstdio>
#include <fstream>
#include <set>

#include <opencv2/videoio.hpp>

#include "panoptes/common/config.hpp"
#include "report.hpp"

namespace panoptes::report {

namespace {

namespace fs = std::filesystem;
namespace pbu = google::protobuf::util;

std::int64_t toInt64(const google::protobuf::Value& v) {
  if (v.kind_case() == google::protobuf::Value::kStringValue) {
    try {
      return std::stoll(v.string_value());
    } catch (const std::exception&) {
      return 0;
    }
  }
  if (v.kind_case() == google::protobuf::Value::kNumberValue) return static_cast<std::int64_t>(v.number_value());
  return 0;
}

std::int64_t field(const google::protobuf::Struct& s, const std::string& name) {
  auto it = s.fields().find(name);
  return it == s.fields().end() ? 0 : toInt64(it->second);
}

// A JSON value holding a message, parsed into `out`.
bool toMessage(const google::protobuf::Value& v, google::protobuf::Message* out) {
  std::string json;
  if (!pbu::MessageToJsonString(v, &json).ok()) return false;
  pbu::JsonParseOptions opt;
  opt.ignore_unknown_fields = true;  // a newer node may add fields
  return pbu::JsonStringToMessage(json, out, opt).ok();
}

// Calls `line_fn(struct)` for every line of `path` that is a JSON object;
// counts the others. Returns false when the file cannot be opened.
template <class F>
bool forEachLine(const fs::path& path, std::vector<std::string>& notes, F&& line_fn) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  int n = 0, bad = 0, first_bad = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    google::protobuf::Struct s;
    if (!pbu::JsonStringToMessage(line, &s).ok() || !line_fn(s)) {
      if (!bad) first_bad = n;
      ++bad;
    }
  }
  if (bad)
    notes.push_back(path.string() + ": " + std::to_string(bad) + " of " + std::to_string(n) +
                    " line(s) unreadable and skipped (first at line " + std::to_string(first_bad) +
                    "; a file cut short by a kill ends in a partial line)");
  return true;
}

void readRecord(Run& run) {
  const fs::path path = run.dir / "record.jsonl";
  run.have_record = forEachLine(path, run.notes, [&](const google::protobuf::Struct& s) {
    if (auto it = s.fields().find("targets3d"); it != s.fields().end()) {
      msg::Targets3D m;
      if (!toMessage(it->second, &m)) return false;
      run.steps.push_back(std::move(m));
      return true;
    }
    if (auto it = s.fields().find("alarm"); it != s.fields().end()) {
      msg::Alarm m;
      if (!toMessage(it->second, &m)) return false;
      run.alarms.push_back(std::move(m));
      return true;
    }
    return false;
  });
  if (!run.have_record) run.notes.push_back(path.string() + ": missing: no 3-D tracks or alarms to draw or score");
}

void readTiming(Run& run) {
  const fs::path path = run.dir / "timing.jsonl";
  run.have_timing = forEachLine(path, run.notes, [&](const google::protobuf::Struct& s) {
    auto topic = s.fields().find("topic");
    if (topic == s.fields().end()) return false;
    const std::string& t = topic->second.string_value();
    Timing tm{field(s, "stamp_ns"), field(s, "sent_ns"), field(s, "receive_ns")};
    if (t == "targets3d") {
      run.step_timing.push_back(tm);
      return true;
    }
    if (t == "alarms") {
      AlarmTiming a;
      static_cast<Timing&>(a) = tm;
      auto st = s.fields().find("state");
      if (st != s.fields().end()) {
        msg::AlarmState parsed;
        if (msg::AlarmState_Parse(st->second.string_value(), &parsed)) a.state = parsed;
      }
      if (auto r = s.fields().find("rule_id"); r != s.fields().end()) a.rule_id = r->second.string_value();
      run.alarm_timing.push_back(std::move(a));
      return true;
    }
    if (t == "status") {
      auto m = s.fields().find("msg");
      if (m == s.fields().end()) return false;
      StatusSample ss;
      ss.receive_ns = tm.receive_ns;
      if (!toMessage(m->second, &ss.status)) return false;
      run.statuses.push_back(std::move(ss));
      return true;
    }
    return false;
  });
  if (!run.have_timing)
    run.notes.push_back(path.string() + ": missing: no latency, CPU or drop figures (panoptes_report record did not run)");
}

// The ground truth exists when every enabled camera renders the same
// synthetic scenario from the same, fixed start time.
void findGroundTruth(Run& run) {
  std::set<std::string> scenarios;
  std::set<std::int64_t> starts;
  for (const auto& c : run.site.site.cameras()) {
    if (!c.enabled()) continue;
    if (!c.has_synthetic()) {
      run.notes.push_back("camera '" + c.id() + "' is not synthetic: no ground truth; accuracy and expected alarms left out");
      return;
    }
    scenarios.insert(c.synthetic().scenario());
    starts.insert(c.synthetic().start_time_ns());
  }
  if (scenarios.size() != 1 || starts.size() != 1) {
    run.notes.push_back("the cameras render different scenarios or start times: ground truth left out");
    return;
  }
  if (*starts.begin() == 0) {
    run.notes.push_back("the synthetic cameras have no fixed start time (synthetic.start_time_ns): ground truth left out");
    return;
  }
  config::Scenario scenario;
  const std::string ref = *scenarios.begin();
  if (ref.empty()) {
    scenario = sim::standardScenario();
  } else {
    const fs::path path = run.site.resolve(ref);
    config::Diagnostics diags;
    auto text = config::readFile(path, &diags);
    if (!text || !config::parseTextProto(*text, path.string(), &scenario, &diags)) {
      run.notes.push_back("scenario " + path.string() + " unreadable, ground truth left out: " + diags.str());
      return;
    }
  }
  std::string error;
  auto world = sim::World::create(scenario, &error);
  if (!world) {
    run.notes.push_back("scenario '" + ref + "': " + error + "; ground truth left out");
    return;
  }
  run.world = std::move(world);
  run.start_ns = *starts.begin();
}

}  // namespace

Run loadRun(const fs::path& run_dir, const fs::path& site_file) {
  config::LoadResult r = config::loadSite(site_file);
  if (!r.ok()) throw std::runtime_error("site " + site_file.string() + ":\n" + r.errors.str());
  Run run;
  run.dir = run_dir;
  run.site = std::move(*r.site);
  for (const auto& c : run.site.site.cameras())
    if (c.enabled()) run.cameras.push_back(c.id());
  readRecord(run);
  readTiming(run);
  findGroundTruth(run);
  return run;
}

cv::VideoWriter openVideo(const std::filesystem::path& out, double fps, cv::Size size) {
  cv::VideoWriter w(out.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('X', 'V', 'I', 'D'), fps, size);
  if (!w.isOpened()) w.open(out.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size);
  return w;
}

std::string fixed(double v, int decimals, int width, bool sign) {
  char buf[64];
  if (sign) std::snprintf(buf, sizeof(buf), "%+*.*f", width, decimals, v);
  else std::snprintf(buf, sizeof(buf), "%*.*f", width, decimals, v);
  return buf;
}

cv::Scalar idColour(std::uint64_t id) {
  // Well-spread hues, bright enough on the dark map.
  static const cv::Scalar kPalette[] = {{60, 60, 230},  {60, 200, 60},  {230, 140, 40}, {40, 200, 230},
                                        {200, 80, 200}, {230, 230, 60}, {120, 120, 255}, {80, 160, 255},
                                        {255, 120, 160}, {160, 255, 120}, {0, 140, 255},  {255, 200, 120}};
  return kPalette[id % (sizeof(kPalette) / sizeof(kPalette[0]))];
}

}  // namespace panoptes::report
