// The summary of a run: targets, alarms (against the scenario's expected
// events when there is a ground truth), 3-D accuracy, latency, CPU per node,
// frames dropped per tracker. Written as text for people and JSON for tools.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "panoptes/common/time.hpp"
#include "report.hpp"
#include "panoptes/eval/events.hpp"
#include "panoptes/eval/targets.hpp"

namespace panoptes::report {

namespace {

using google::protobuf::ListValue;
using google::protobuf::Struct;
using google::protobuf::Value;

constexpr double kWarmupS = 2.0;  // left out of latency and accuracy: discovery, background models

Value num(double v) {
  Value x;
  x.set_number_value(std::isfinite(v) ? v : 0.0);
  return x;
}
Value str(const std::string& s) {
  Value x;
  x.set_string_value(s);
  return x;
}
Value boolean(bool b) {
  Value x;
  x.set_bool_value(b);
  return x;
}
Value object(Struct s) {
  Value x;
  *x.mutable_struct_value() = std::move(s);
  return x;
}
Value list(std::vector<Value> items) {
  Value x;
  for (auto& i : items) *x.mutable_list_value()->add_values() = std::move(i);
  return x;
}
Value null() {
  Value x;
  x.set_null_value(google::protobuf::NULL_VALUE);
  return x;
}
void set(Struct& s, const std::string& k, Value v) { (*s.mutable_fields())[k] = std::move(v); }

struct Stat {
  std::vector<double> values;
  double p(double q) const { return panoptes::percentile(values, q); }
  Value json() const {
    Struct s;
    set(s, "count", num(static_cast<double>(values.size())));
    set(s, "p50", num(p(50)));
    set(s, "p99", num(p(99)));
    set(s, "max", num(values.empty() ? 0 : *std::max_element(values.begin(), values.end())));
    return object(std::move(s));
  }
  std::string text() const {
    if (values.empty()) return "no samples";
    return "p50 " + fixed(p(50), 1) + " ms, p99 " + fixed(p(99), 1) + " ms, max " +
           fixed(*std::max_element(values.begin(), values.end()), 1) + " ms (" + std::to_string(values.size()) + " samples)";
  }
};

struct NodeFigures {
  std::string id, role, vendor, camera;
  std::vector<double> cpu;
  double rss_mb = 0;
  int samples = 0, degraded = 0;
  double processing_p99_ms = 0;  // worst 1 s period
  // --record's thread: % of a core per period (its CPU time)
  std::vector<double> record_cpu;
  bool stopped = false;  // its STOPPING status was seen
  msg::NodeStatus last;  // last status before STOPPING
};

double metric(const msg::NodeStatus& s, const std::string& k) {
  auto it = s.metrics().find(k);
  return it == s.metrics().end() ? 0.0 : it->second;
}

std::uint64_t topicCount(const msg::NodeStatus& s, const std::string& topic, const std::string& dir) {
  for (const auto& t : s.topics())
    if (t.topic() == topic && t.direction() == dir) return t.count();
  return 0;
}

std::string targetsOf(const msg::Alarm& a) {
  std::string s;
  for (auto id : a.target_ids()) s += (s.empty() ? "#" : ",#") + std::to_string(id);
  return s.empty() ? "-" : s;
}

}  // namespace

std::string writeSummary(Run& run, const std::optional<VideoInfo>& mosaic, const std::optional<VideoInfo>& map) {
  std::ostringstream t;
  Struct j;
  const auto& site = run.site.site;
  const Nanos origin = run.world ? run.start_ns : (run.steps.empty() ? 0 : run.steps.front().time_ns());
  auto rel = [&](Nanos ns) { return toSeconds(ns - origin); };

  t << "Panoptes run summary: site '" << site.name() << "', " << run.cameras.size() << " camera(s), run folder "
    << run.dir.string() << "\n";
  set(j, "site", str(site.name()));
  set(j, "run_dir", str(run.dir.string()));
  {
    std::vector<Value> cams;
    for (const auto& c : run.cameras) cams.push_back(str(c));
    set(j, "cameras", list(std::move(cams)));
  }
  set(j, "ground_truth", boolean(run.world.has_value()));
  if (run.world) set(j, "scenario", str(run.world->scenario().name()));

  // --- targets
  double duration_s = 0;
  {
    std::set<std::uint64_t> ids;
    int most = 0;
    for (const auto& s : run.steps) {
      int n = 0;
      for (const auto& x : s.targets())
        if (x.state() == msg::TARGET_CONFIRMED || x.state() == msg::TARGET_COASTING) {
          ids.insert(x.global_id());
          ++n;
        }
      most = std::max(most, n);
    }
    if (run.steps.size() > 1) duration_s = toSeconds(run.steps.back().time_ns() - run.steps.front().time_ns());
    const double hz = duration_s > 0 ? static_cast<double>(run.steps.size() - 1) / duration_s : 0;
    t << "Run: " << fixed(duration_s, 1) << " s of fusion steps, " << run.steps.size() << " step(s) (" << fixed(hz, 1)
      << " Hz)\n";
    t << "Targets: " << ids.size() << " distinct confirmed global id(s), up to " << most << " at once\n";
    Struct s;
    set(s, "steps", num(static_cast<double>(run.steps.size())));
    set(s, "step_rate_hz", num(hz));
    set(s, "duration_s", num(duration_s));
    set(s, "distinct_confirmed", num(static_cast<double>(ids.size())));
    set(s, "max_simultaneous", num(most));
    set(j, "targets", object(std::move(s)));
  }

  // --- alarms
  {
    int raised = 0, cleared = 0;
    std::vector<Value> items;
    std::ostringstream lines;
    for (const auto& a : run.alarms) {
      if (a.state() == msg::CLEARED) ++cleared;
      if (a.state() != msg::RAISED) continue;
      ++raised;
      lines << "  " << fixed(rel(a.time_ns()), 1, 7) + " s" << "  " << a.rule_kind() << " " << a.rule_id() << "  "
            << targetsOf(a) << " at (" << fixed(a.where().x(), 1) << ", " << fixed(a.where().y(), 1) << ")  "
            << a.message() << "\n";
      Struct x;
      set(x, "time_s", num(rel(a.time_ns())));
      set(x, "alarm_id", str(a.alarm_id()));
      set(x, "rule_id", str(a.rule_id()));
      set(x, "kind", str(a.rule_kind()));
      std::vector<Value> ids;
      for (auto id : a.target_ids()) ids.push_back(num(static_cast<double>(id)));
      set(x, "targets", list(std::move(ids)));
      set(x, "x", num(a.where().x()));
      set(x, "y", num(a.where().y()));
      set(x, "message", str(a.message()));
      items.push_back(object(std::move(x)));
    }
    t << "Alarms: " << raised << " raised, " << cleared << " cleared" << (run.world ? " (times from scenario start)" : "")
      << "\n"
      << lines.str();
    Struct s;
    set(s, "raised", num(raised));
    set(s, "cleared", num(cleared));
    set(s, "list", list(std::move(items)));
    if (run.world) {
      const double run_s = run.steps.empty() ? 0 : rel(run.steps.back().time_ns());
      std::vector<eval::ReportedAlarm> reported;
      for (const auto& a : run.alarms) reported.push_back(eval::reportedAlarm(a, run.start_ns));
      eval::EventOptions eo;
      eo.until_s = run_s;
      const eval::EventReport er =
          eval::matchEvents(eval::expectedAlarms(*run.world, false), reported, &*run.world, eo);
      t << "Expected events of scenario '" << run.world->scenario().name() << "' within the run (" << fixed(run_s, 1)
        << " s): " << er.expected.size() << "; " << er.matched << " matched, " << er.missed << " missed, "
        << er.duplicates.size() << " duplicate and " << er.false_alarms.size() << " other alarm(s)\n";
      std::vector<Value> ev;
      for (const auto& r : er.expected) {
        const auto& e = r.event;
        t << "  " << (r.alarm >= 0 ? "matched " : "MISSED  ") << fixed(e.time_s, 1, 6) + " s" << "  " << e.kind << " "
          << e.rule_id << " walker " << e.walker_id << (e.direction.empty() ? "" : " " + e.direction);
        if (r.alarm >= 0) t << "  -> alarm " << targetsOf(run.alarms[static_cast<std::size_t>(r.alarm)]) << " " << fixed(r.delay_s, 1, 0, true) + " s";
        t << "\n";
        Struct x;
        set(x, "time_s", num(e.time_s));
        set(x, "kind", str(e.kind));
        set(x, "rule_id", str(e.rule_id));
        set(x, "walker", num(e.walker_id));
        set(x, "matched", boolean(r.alarm >= 0));
        set(x, "alarm_id", r.alarm >= 0 ? str(run.alarms[static_cast<std::size_t>(r.alarm)].alarm_id()) : null());
        set(x, "delay_s", r.alarm >= 0 ? num(r.delay_s) : null());
        ev.push_back(object(std::move(x)));
      }
      for (const auto* list : {&er.duplicates, &er.false_alarms})
        for (int i : *list) {
          const auto& a = run.alarms[static_cast<std::size_t>(i)];
          t << (list == &er.duplicates ? "  again   " : "  extra   ") << fixed(rel(a.time_ns()), 1, 6) + " s" << "  "
            << a.rule_kind() << " " << a.rule_id() << " " << targetsOf(a) << "\n";
        }
      Struct x;
      set(x, "events", num(static_cast<double>(er.expected.size())));
      set(x, "matched", num(er.matched));
      set(x, "missed", num(er.missed));
      set(x, "duplicates", num(static_cast<double>(er.duplicates.size())));
      set(x, "extra", num(static_cast<double>(er.false_alarms.size())));
      set(x, "list", list(std::move(ev)));
      set(s, "expected", object(std::move(x)));
    }
    set(j, "alarms", object(std::move(s)));
  }

  // --- accuracy
  if (run.world) {
    eval::AccuracyOptions opt;
    opt.warmup_s = kWarmupS;
    const eval::Accuracy a = eval::scoreTargets(*run.world, run.start_ns, run.steps, opt);
    t << "3-D accuracy against the ground truth (confirmed and coasting targets, matched within " << fixed(opt.match_m, 1)
      << " m, after " << fixed(opt.warmup_s, 0) << " s): RMSE " << fixed(a.rmse_m, 3) << " m, MODA " << fixed(a.moda, 3)
      << ", recall " << fixed(a.recall, 3) << ", precision " << fixed(a.precision, 3) << ", " << a.id_switches
      << " id switch(es), " << a.walkers_seen << " of " << a.walkers_present << " walkers found; " << a.steps
      << " steps\n";
    Struct s;
    set(s, "match_m", num(opt.match_m));
    set(s, "steps", num(static_cast<double>(a.steps)));
    set(s, "rmse_m", num(a.rmse_m));
    set(s, "moda", num(a.moda));
    set(s, "recall", num(a.recall));
    set(s, "precision", num(a.precision));
    set(s, "false_positives", num(static_cast<double>(a.false_positives)));
    set(s, "id_switches", num(static_cast<double>(a.id_switches)));
    set(s, "walkers_found", num(a.walkers_seen));
    set(s, "walkers_present", num(a.walkers_present));
    set(j, "accuracy", object(std::move(s)));
  } else {
    t << "3-D accuracy: no ground truth for this site (left out)\n";
    set(j, "accuracy", null());
  }

  // --- latency (from the recorder's receive times)
  {
    const Nanos first = run.step_timing.empty() ? 0 : run.step_timing.front().stamp_ns;
    const Nanos from = (run.world ? run.start_ns : first) + fromSeconds(kWarmupS);
    Stat target, alarm_all, alarm_raised, fusion_out;
    for (const auto& x : run.step_timing) {
      if (x.stamp_ns < from) continue;
      target.values.push_back(toMs(x.receive_ns - x.stamp_ns));
      fusion_out.values.push_back(toMs(x.sent_ns - x.stamp_ns));
    }
    for (const auto& x : run.alarm_timing) {
      if (x.stamp_ns < from) continue;
      alarm_all.values.push_back(toMs(x.receive_ns - x.stamp_ns));
      if (x.state == msg::RAISED) alarm_raised.values.push_back(toMs(x.receive_ns - x.stamp_ns));
    }
    t << "Latency, capture to received by a listener (after " << fixed(kWarmupS, 0) << " s):\n"
      << "  capture -> 3-D target:        " << target.text() << "\n"
      << "  capture -> alarm (raised):    " << alarm_raised.text() << "\n"
      << "  capture -> alarm (all states): " << alarm_all.text() << "\n"
      << "  capture -> fusion publish:    " << fusion_out.text() << "\n";
    Struct s;
    set(s, "capture_to_target_ms", target.json());
    set(s, "capture_to_alarm_ms", alarm_raised.json());
    set(s, "capture_to_alarm_any_state_ms", alarm_all.json());
    set(s, "capture_to_fusion_publish_ms", fusion_out.json());
    set(s, "warmup_s", num(kWarmupS));
    set(s, "measured", boolean(run.have_timing));
    set(j, "latency", object(std::move(s)));
  }

  // --- nodes: CPU, memory, drops
  {
    std::map<std::string, NodeFigures> nodes;
    for (const auto& ss : run.statuses) {
      const auto& s = ss.status;
      NodeFigures& n = nodes[s.node_id()];
      n.id = s.node_id();
      if (!s.role().empty()) n.role = s.role();
      if (!s.dds_vendor().empty()) n.vendor = s.dds_vendor();
      if (!s.camera_id().empty()) n.camera = s.camera_id();  // not in the STOPPING status
      if (s.state() == msg::STOPPING) {
        n.stopped = true;
        continue;
      }
      // The first status comes right at start (no CPU period yet).
      if (n.samples++ > 0) n.cpu.push_back(s.cpu_percent());
      n.rss_mb = std::max(n.rss_mb, static_cast<double>(s.rss_bytes()) / (1024.0 * 1024.0));
      if (s.state() == msg::DEGRADED) ++n.degraded;
      n.processing_p99_ms = std::max(n.processing_p99_ms, metric(s, "processing_p99_ms"));
      if (s.metrics().count("record_cpu_percent")) n.record_cpu.push_back(metric(s, "record_cpu_percent"));
      n.last = s;
    }
    auto order = [](const std::string& role) {
      const char* roles[] = {"camera", "tracker", "fusion", "alarm"};
      for (int i = 0; i < 4; ++i)
        if (role == roles[i]) return i;
      return 4;
    };
    std::vector<const NodeFigures*> sorted;
    for (const auto& [id, n] : nodes) sorted.push_back(&n);
    std::sort(sorted.begin(), sorted.end(), [&](auto* a, auto* b) {
      return std::pair(order(a->role), a->id) < std::pair(order(b->role), b->id);
    });
    t << "Nodes (CPU in % of one core, mean and max over the run's 1 Hz statuses):\n";
    char line[256];
    std::snprintf(line, sizeof(line), "  %-22s %-8s %-11s %8s %8s %8s %9s\n", "node", "role", "vendor", "cpu", "cpu max",
                  "rss MB", "degraded");
    t << line;
    std::vector<Value> nj, tj;
    double total_cpu = 0;
    for (const auto* n : sorted) {
      double mean = 0;
      for (double c : n->cpu) mean += c;
      mean = n->cpu.empty() ? 0 : mean / static_cast<double>(n->cpu.size());
      total_cpu += mean;
      const double mx = n->cpu.empty() ? 0 : *std::max_element(n->cpu.begin(), n->cpu.end());
      std::snprintf(line, sizeof(line), "  %-22s %-8s %-11s %8.1f %8.1f %8.0f %9d%s\n", n->id.c_str(), n->role.c_str(),
                    n->vendor.empty() ? "-" : n->vendor.c_str(), mean, mx, n->rss_mb, n->degraded, n->stopped ? "" : "  (no STOPPING seen)");
      t << line;
      Struct x;
      set(x, "id", str(n->id));
      set(x, "role", str(n->role));
      set(x, "vendor", str(n->vendor));
      set(x, "cpu_percent_mean", num(mean));
      set(x, "cpu_percent_max", num(mx));
      set(x, "rss_mb", num(n->rss_mb));
      set(x, "degraded_statuses", num(n->degraded));
      set(x, "stopped_cleanly", boolean(n->stopped));
      nj.push_back(object(std::move(x)));
    }
    t << "  total CPU " << fixed(total_cpu, 0) << " % of one core\n";
    t << "Frames per tracker:\n";
    std::uint64_t total_dropped = 0;
    for (const auto* n : sorted) {
      if (n->role != "tracker") continue;
      const auto received = topicCount(n->last, "panoptes/frames", "sub");
      const auto dropped = static_cast<std::uint64_t>(metric(n->last, "dropped_frames"));
      const auto lost = static_cast<std::uint64_t>(metric(n->last, "lost_frames"));
      total_dropped += dropped + lost;
      t << "  " << n->camera << ": " << received << " received, " << dropped << " dropped (queue full), " << lost
        << " lost on the bus (sequence gaps), processing p99 up to " << fixed(n->processing_p99_ms, 1) << " ms";
      Struct x;
      if (n->last.metrics().count("recorded_frames")) {
        double rec_cpu = 0;
        for (double c : n->record_cpu) rec_cpu += c;
        rec_cpu = n->record_cpu.empty() ? 0 : rec_cpu / static_cast<double>(n->record_cpu.size());
        t << "; recorded " << metric(n->last, "recorded_frames") << " (" << metric(n->last, "record_dropped")
          << " dropped, " << metric(n->last, "record_errors") << " errors), the recorder " << fixed(rec_cpu, 1)
          << " % of a core";
        set(x, "recorded_frames", num(metric(n->last, "recorded_frames")));
        set(x, "record_dropped", num(metric(n->last, "record_dropped")));
        set(x, "record_errors", num(metric(n->last, "record_errors")));
        set(x, "record_cpu_percent", num(rec_cpu));
      }
      t << "\n";
      set(x, "camera", str(n->camera));
      set(x, "node", str(n->id));
      set(x, "frames_received", num(static_cast<double>(received)));
      set(x, "dropped_frames", num(static_cast<double>(dropped)));
      set(x, "lost_frames", num(static_cast<double>(lost)));
      tj.push_back(object(std::move(x)));
    }
    if (tj.empty()) t << "  no tracker status seen\n";
    set(j, "nodes", list(std::move(nj)));
    set(j, "trackers", list(std::move(tj)));
    set(j, "total_cpu_percent", num(total_cpu));
    set(j, "frames_dropped_total", num(static_cast<double>(total_dropped)));
  }

  // --- outputs and notes
  {
    Struct v;
    auto video = [&](const char* name, const std::optional<VideoInfo>& x) {
      if (!x) {
        t << "  " << name << ": not written\n";
        set(v, name, null());
        return;
      }
      t << "  " << name << ": " << x->path << " (" << x->width << "x" << x->height << ", " << x->frames << " frames at "
        << fixed(x->fps, 0) << " fps)\n";
      Struct s;
      set(s, "path", str(x->path));
      set(s, "frames", num(x->frames));
      set(s, "width", num(x->width));
      set(s, "height", num(x->height));
      set(s, "fps", num(x->fps));
      set(v, name, object(std::move(s)));
    };
    t << "Videos:\n";
    video("mosaic", mosaic);
    video("map", map);
    set(j, "videos", object(std::move(v)));
    std::vector<Value> notes;
    if (!run.notes.empty()) t << "Notes:\n";
    for (const auto& n : run.notes) {
      t << "  - " << n << "\n";
      notes.push_back(str(n));
    }
    set(j, "notes", list(std::move(notes)));
  }

  const std::string text = t.str();
  std::ofstream(run.dir / "summary.txt") << text;
  std::string json;
  google::protobuf::util::JsonPrintOptions opt;
  opt.add_whitespace = true;
  (void)google::protobuf::util::MessageToJsonString(j, &json, opt);
  std::ofstream(run.dir / "summary.json") << json;
  return text;
}

}  // namespace panoptes::report
