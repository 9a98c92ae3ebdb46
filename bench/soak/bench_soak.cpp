// Soak: the whole system for a long time (issue 13 item 3), and each node's
// memory over it. Eleven processes as the demo runs them (four synthetic
// camera nodes on Cyclone DDS looping the standard scenario, or a scenario
// file's cameras; a tracker each, fusion, alarms and the console on Fast
// DDS), with one extra rule, a zone over the whole area, so that every
// target raises an alarm that is updated each second and cleared when it
// leaves: target ids, alarm ids and alarm instances churn all the time, as
// on a site over days. Each node's resident set (NodeStatus.rss_bytes, its
// own /proc reading, 1 Hz) is kept.
//
// Printed: each node's RSS every --every seconds; then per node, over the
// time after --warmup, the least-squares slope (KiB per minute, with its
// 95 % interval), the growth it implies over that time as a ratio of the
// node's own RSS at the warm-up's end (the baseline, measured in this run),
// the residual noise (standard deviation around the line), the same growth
// over the last half of that time alone, and a verdict: FLAT when the
// growth is within the noise (at most twice the residual deviation, or 1 %
// of the baseline, whichever is more); PLATEAU when it is not but the last
// half's is (a high-water mark reached late: the tracker keeps freed heap
// for speed, so its RSS is its peak working set); GROWS otherwise (a leak
// grows in both halves). Exits 1 when a node died or stopped reporting, or
// (--strict) when any node GROWS; 2 on bad flags.
//
//   bench_soak [--seconds S] [--warmup S] [--every S] [--scenario FILE] [--out DIR] [--strict]
//              [--load-every S] [--load-threads N] [--trim-after S] [--trim-every S]
//   bench_soak --analyze DIR [--warmup S]   (the table again from a kept run)
//
// The documented run is one hour (bench/README.md); CI runs 90 s to keep
// the bench working (too short to judge a slope).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "support/files.hpp"
#include "support/process.hpp"
#include "support/site_text.hpp"

using namespace panoptes;
namespace fs = std::filesystem;
using testing::slurp;

namespace {

constexpr std::uint32_t kDomain = 79;  // this bench's own DDS domain
constexpr double kStartInS = 10;       // frame 0 this long after the site is written

struct Point {
  double t_s;  // since the start of the run
  double rss;  // bytes
};

// Least squares of y on t: slope, its standard error, residual deviation.
struct Fit {
  double slope = 0, slope_se = 0, residual_sd = 0, mean = 0;
  std::size_t n = 0;
};
Fit fitLine(const std::vector<Point>& p) {
  Fit f;
  f.n = p.size();
  if (p.size() < 3) return f;
  double mt = 0, my = 0;
  for (const auto& x : p) mt += x.t_s, my += x.rss;
  mt /= static_cast<double>(p.size());
  my /= static_cast<double>(p.size());
  double stt = 0, sty = 0;
  for (const auto& x : p) stt += (x.t_s - mt) * (x.t_s - mt), sty += (x.t_s - mt) * (x.rss - my);
  if (stt <= 0) return f;
  f.slope = sty / stt;
  f.mean = my;
  double sse = 0;
  for (const auto& x : p) {
    const double r = x.rss - (my + f.slope * (x.t_s - mt));
    sse += r * r;
  }
  const double dof = static_cast<double>(p.size()) - 2;
  f.residual_sd = std::sqrt(sse / dof);
  f.slope_se = f.residual_sd / std::sqrt(stt);
  return f;
}

double mib(double bytes) { return bytes / (1024.0 * 1024.0); }

struct Table {
  bool grows = false;
  std::string failure;
};

// The verdict table over the points at or after `from` (seconds of the run).
Table printTable(const std::map<std::string, std::vector<Point>>& rss, const std::vector<std::string>& ids, double from) {
  std::printf("%-14s %9s %9s %16s %12s %9s %14s %8s  %s\n", "node", "base MiB", "end MiB", "slope KiB/min", "growth/base",
              "noise KiB", "last half/base", "samples", "verdict");
  Table out;
  for (const auto& id : ids) {
    std::vector<Point> after;
    const auto it = rss.find(id);
    if (it != rss.end())
      for (const auto& p : it->second)
        if (p.t_s >= from) after.push_back(p);
    if (after.size() < 10) {
      std::printf("%-14s %9s %9s %16s %12s %9s %14s %8zu  %s\n", id.c_str(), "-", "-", "-", "-", "-", "-", after.size(),
                  "too few samples");
      if (out.failure.empty()) out.failure = id + ": fewer than 10 status reports after the warm-up";
      continue;
    }
    const Fit f = fitLine(after);
    const double span_s = after.back().t_s - after.front().t_s;
    const double base = after.front().rss;
    const double growth = f.slope * span_s;
    const double noise = std::max(2 * f.residual_sd, 0.01 * base);
    const bool flat = std::abs(growth) <= noise;
    // The last half on its own.
    const std::vector<Point> late(after.begin() + static_cast<std::ptrdiff_t>(after.size() / 2), after.end());
    const Fit g = fitLine(late);
    const double late_growth = g.slope * (late.back().t_s - late.front().t_s);
    const bool late_flat = std::abs(late_growth) <= std::max(2 * g.residual_sd, 0.01 * base);
    const char* verdict = flat ? "FLAT" : late_flat ? "PLATEAU" : "GROWS";
    out.grows = out.grows || (!flat && !late_flat);
    char slope[48];
    std::snprintf(slope, sizeof slope, "%.1f +- %.1f", f.slope * 60 / 1024, 1.96 * f.slope_se * 60 / 1024);
    std::printf("%-14s %9.1f %9.1f %16s %+12.4f %9.0f %+14.4f %8zu  %s\n", id.c_str(), mib(base), mib(after.back().rss),
                slope, growth / base, f.residual_sd / 1024, late_growth / base, after.size(), verdict);
  }
  return out;
}

// --analyze: the table again from a kept run's rss.csv (another warm-up).
int analyze(const fs::path& csv_path, double warmup) {
  std::ifstream csv(csv_path);
  if (!csv) {
    std::cerr << "bench_soak: cannot read " << csv_path.string() << "\n";
    return 2;
  }
  std::map<std::string, std::vector<Point>> rss;
  std::string line;
  std::getline(csv, line);  // header
  for (int n = 2; std::getline(csv, line); ++n) {
    std::stringstream ss(line);
    std::string id, t, b;
    if (!std::getline(ss, id, ',') || !std::getline(ss, t, ',') || !std::getline(ss, b)) {
      std::cerr << "bench_soak: " << csv_path.string() << ":" << n << ": not 'node,t_s,rss_bytes'\n";
      return 2;
    }
    try {
      rss[id].push_back({std::stod(t), std::stod(b)});
    } catch (const std::exception&) {
      std::cerr << "bench_soak: " << csv_path.string() << ":" << n << ": not numbers: " << line << "\n";
      return 2;
    }
  }
  std::vector<std::string> ids;
  for (const auto& [id, p] : rss) ids.push_back(id);
  std::printf("bench_soak: %s, %zu nodes, slope after %.0f s of warm-up\n\n", csv_path.string().c_str(), ids.size(), warmup);
  const Table t = printTable(rss, ids, kStartInS + warmup);
  if (!t.failure.empty()) std::printf("FAIL: %s\n", t.failure.c_str());
  return t.failure.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags("bench_soak", "The whole system for a long time: each node's RSS over time and its slope.");
  flags.option("seconds", "S", "how long to run (the documented run: 3600)", "3600")
      .option("warmup", "S", "seconds left out of the slope at the start (default: a tenth of the run, at least 30)")
      .option("every", "S", "print every node's RSS this often (default: a twelfth of the run)")
      .option("scenario", "FILE", "a scenario file, looped (default: the built-in standard scenario)")
      .option("out", "DIR", "run folder to keep, with each node's log and rss.csv (default: a temporary one, removed)")
      .option("load-every", "S",
              "after the warm-up, every S seconds, load the cores for 20 s with busy threads of the bench's own (a "
              "host's load peaks: the trackers fall behind and frames queue up)")
      .option("load-threads", "N", "busy threads of each load peak (default: two per core)")
      .option("trim-after", "S", "the trackers' --trim-after (0: they keep the heap a backlog took)")
      .option("trim-every", "S", "the trackers' --trim-every (0: they trim only after a backlog)")
      .option("analyze", "DIR", "print the table again from a kept run folder's rss.csv (with --warmup), run nothing")
      .flag("strict", "exit 1 when a node's memory grows beyond the noise");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  const auto seconds = flags.getDouble("seconds", std::cerr);
  if (!seconds || *seconds < 30 || *seconds > 7 * 86400) {
    std::cerr << "bench_soak: --seconds must be within 30..604800\n";
    return 2;
  }
  double warmup = std::max(30.0, *seconds / 10);
  if (flags.isSet("warmup")) {
    const auto w = flags.getDouble("warmup", std::cerr);
    if (!w || *w < 0 || *w > *seconds - 20) {
      std::cerr << "bench_soak: --warmup must be within 0..(--seconds - 20)\n";
      return 2;
    }
    warmup = *w;
  }
  if (flags.isSet("analyze")) return analyze(fs::path(flags.get("analyze")) / "rss.csv", warmup);
  double every = *seconds / 12;
  if (flags.isSet("every")) {
    const auto e = flags.getDouble("every", std::cerr);
    if (!e || *e < 1) {
      std::cerr << "bench_soak: --every must be at least 1 (seconds)\n";
      return 2;
    }
    every = *e;
  }
  double load_every = 0;
  if (flags.isSet("load-every")) {
    const auto l = flags.getDouble("load-every", std::cerr);
    if (!l || *l < 30) {
      std::cerr << "bench_soak: --load-every must be at least 30 (seconds; each load lasts 20)\n";
      return 2;
    }
    load_every = *l;
  }
  unsigned load_threads = 2 * std::max(1u, std::thread::hardware_concurrency());
  if (flags.isSet("load-threads")) {
    const auto n = flags.getInt("load-threads", std::cerr);
    if (!n || *n < 1 || *n > 256) {
      std::cerr << "bench_soak: --load-threads must be within 1..256\n";
      return 2;
    }
    load_threads = static_cast<unsigned>(*n);
  }
  std::vector<std::string> tracker_extra;
  for (const char* f : {"trim-after", "trim-every"})
    if (flags.isSet(f)) {
      tracker_extra.push_back(std::string("--") + f);
      tracker_extra.push_back(flags.get(f));
    }
  const std::string scenario_file = flags.get("scenario");
  std::string error;
  auto scenario = sim::scenarioFrom(scenario_file.empty() ? "standard" : scenario_file, &error);
  if (!scenario) {
    std::cerr << "bench_soak: --scenario " << scenario_file << ": " << error << "\n";
    return 2;
  }
  const bool keep = flags.isSet("out");
  const fs::path dir = keep ? fs::path(flags.get("out")) : fs::temp_directory_path() / ("bench-soak-" + std::to_string(getpid()));
  fs::create_directories(dir / "logs");
  const std::string bin = std::string(BUILD_DIR) + "/bin/";

  // The site: the scenario looped, a JSON-lines sink, the whole-area zone.
  const std::string site = (dir / "site.pbtxt").string();
  {
    std::vector<std::string> args = {bin + "panoptes_site", "--out", site, "--start-in", std::to_string(kStartInS),
                                     "--loop", "--no-log-sink", "--sink-jsonl", (dir / "alarms.jsonl").string(),
                                     "--data-dir", (dir / "data").string()};
    if (scenario_file.empty()) args.push_back("--standard");
    else args.insert(args.end(), {"--scenario", scenario_file});
    testing::Process p(args, {}, (dir / "logs" / "site.log").string());
    if (p.wait(std::chrono::seconds(30)) != 0) {
      std::cerr << "bench_soak: panoptes_site failed:\n" << slurp(dir / "logs" / "site.log");
      return 1;
    }
    const config::Site& a = scenario->site();
    std::ofstream(site, std::ios::app)
        << "\n# bench_soak: every target in the area raises an alarm, updated each second, cleared when it leaves.\n"
        << testing::wholeAreaRule(a, "soak_all");
  }

  // A listener (Fast DDS) on the bus before the nodes start: their status (RSS), the
  // alarms and targets (churn, to say how much the run went through).
  const std::string partition = "soak-" + std::to_string(getpid());
  bus::ParticipantOptions o;
  o.vendor = bus::Vendor::FastDds;  // as the alarm node (a Cyclone reader traces each dispose: docs/dds.md)
  o.domain_id = kDomain;
  o.partition = partition;
  auto participant = bus::Participant::open(o);
  std::mutex mutex;
  std::map<std::string, std::vector<Point>> rss;  // node id -> points
  std::map<std::string, double> last_report;       // node id -> time of its last status
  // node id -> its latest heap figures ("name") and those at the warm-up's end ("name@warmup")
  std::map<std::string, std::map<std::string, double>> figures;
  std::set<std::string> stopped;
  std::set<std::string> alarm_ids;
  std::set<std::uint64_t> target_ids;
  long alarm_messages = 0, steps = 0;
  const Nanos t0 = wallNs();
  bus::Subscriber<msg::NodeStatus> status(*participant, bus::Topic::Status, [&](bus::Sample<msg::NodeStatus>&& s) {
    std::lock_guard lock(mutex);
    const double t = toSeconds(s.info.receive_ns - t0);
    if (s.msg.state() == msg::STOPPING) {
      stopped.insert(s.msg.node_id());
      return;
    }
    if (s.msg.rss_bytes() > 0) rss[s.msg.node_id()].push_back({t, static_cast<double>(s.msg.rss_bytes())});
    auto& f = figures[s.msg.node_id()];
    for (const char* name : {"heap_trims", "dropped_frames", "heap_used_bytes", "heap_free_bytes"})
      if (const auto it = s.msg.metrics().find(name); it != s.msg.metrics().end()) {
        if (t <= kStartInS + warmup || !f.count(std::string(name) + "@warmup")) f[std::string(name) + "@warmup"] = it->second;
        f[name] = it->second;
      }
    last_report[s.msg.node_id()] = t;
  });
  bus::Subscriber<msg::Alarm> alarms(*participant, bus::Topic::Alarms, [&](bus::Sample<msg::Alarm>&& s) {
    std::lock_guard lock(mutex);
    ++alarm_messages;
    alarm_ids.insert(s.msg.alarm_id());
  });
  bus::Subscriber<msg::Targets3D> targets(*participant, bus::Topic::Targets3D, [&](bus::Sample<msg::Targets3D>&& s) {
    std::lock_guard lock(mutex);
    ++steps;
    for (const auto& x : s.msg.targets()) target_ids.insert(x.global_id());
  });

  // The nodes, as deploy/run-local.sh starts them (no recording: the soak
  // is about state, bench_e2e --record about the recording's cost).
  std::vector<std::string> cameras;
  for (const auto& c : scenario->site().cameras()) cameras.push_back(c.id());
  std::map<std::string, std::unique_ptr<testing::Process>> nodes;
  const std::vector<std::string> common = {"--config", site, "--domain", std::to_string(kDomain), "--partition", partition,
                                           "--log-level", "warn"};
  auto start = [&](const std::string& id, const std::string& exe, const std::string& dds, std::vector<std::string> extra) {
    std::vector<std::string> args = {bin + exe, "--dds", dds};
    args.insert(args.end(), common.begin(), common.end());
    args.insert(args.end(), extra.begin(), extra.end());
    nodes[id] = std::make_unique<testing::Process>(args, std::vector<std::string>{}, (dir / "logs" / (id + ".log")).string());
  };
  start("console", "console_node", "fastdds", {"--port", "0", "--node-id", "console"});
  start("fusion", "fusion_node", "fastdds", {"--node-id", "fusion"});
  start("alarm", "alarm_node", "fastdds", {"--node-id", "alarm"});
  for (const auto& cam : cameras) {
    std::vector<std::string> tracker_args = {"--camera", cam, "--node-id", "tracker-" + cam};
    tracker_args.insert(tracker_args.end(), tracker_extra.begin(), tracker_extra.end());
    start("tracker-" + cam, "tracker_node", "fastdds", tracker_args);
    start("camera-" + cam, "camera_node", "cyclonedds", {"--camera", cam, "--node-id", "camera-" + cam});
  }
  std::printf("bench_soak: %zu processes (%zu cameras looping scenario '%s' of %.0f s; trackers, fusion, alarms and the\n"
              "console on Fast DDS), %.0f s, slope after %.0f s of warm-up; every target raises an alarm\n\n",
              nodes.size(), cameras.size(), scenario->name().c_str(), scenario->duration_s(), *seconds, warmup);

  // Run, printing every node's RSS every `every` seconds.
  std::vector<std::string> ids;
  for (const auto& [id, p] : nodes) ids.push_back(id);
  std::printf("%8s", "t s");
  for (const auto& id : ids) std::printf(" %12s", id.c_str());
  std::printf("   (RSS MiB)\n");
  std::string failure;
  const double end_s = kStartInS + *seconds;
  double next_print = kStartInS + every;
  // --load-every: busy threads (--load-threads), for 20 s each time.
  std::atomic<bool> loading{false}, quit{false};
  std::vector<std::thread> burners;
  if (load_every > 0)
    for (unsigned i = 0; i < load_threads; ++i)
      burners.emplace_back([&] {
        volatile std::uint64_t x = 0;
        while (!quit) {
          if (!loading) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            continue;
          }
          for (int k = 0; k < 1'000'000; ++k) x = x + static_cast<std::uint64_t>(k);
        }
      });
  double next_load = kStartInS + warmup + load_every, load_until = -1;
  int loads = 0;
  while (failure.empty()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    const double now = toSeconds(wallNs() - t0);
    if (load_every > 0 && now >= next_load && now + 20 < end_s) {
      loading = true;
      load_until = now + 20;
      next_load += load_every;
      ++loads;
    }
    if (loading && now >= load_until) loading = false;
    for (auto& [id, p] : nodes)
      if (!p->running()) failure = id + " died (log: " + (dir / "logs" / (id + ".log")).string() + ")";
    std::lock_guard lock(mutex);
    if (now > kStartInS + 20)
      for (const auto& id : ids)
        if (!last_report.count(id) || now - last_report[id] > 10)
          failure = id + " has not reported its status for 10 s";
    if (now >= next_print || now >= end_s) {
      std::printf("%8.0f", now);
      for (const auto& id : ids) {
        const auto it = rss.find(id);
        if (it == rss.end() || it->second.empty()) std::printf(" %12s", "-");
        else std::printf(" %12.1f", mib(it->second.back().rss));
      }
      std::printf("\n");
      std::fflush(stdout);
      next_print += every;
    }
    if (now >= end_s) break;
  }
  quit = true;
  for (auto& t : burners) t.join();
  if (load_every > 0) std::printf("\nload peaks: %d of 20 s each, every %.0f s after the warm-up\n", loads, load_every);
  std::vector<std::string> unclean;
  for (auto& [id, p] : nodes)
    if (p->running()) p->signal(SIGTERM);
  for (auto& [id, p] : nodes)
    if (p->wait(std::chrono::seconds(10)) != 0) unclean.push_back(id);

  std::lock_guard lock(mutex);
  {
    std::ofstream csv(dir / "rss.csv");
    csv << "node,t_s,rss_bytes\n";
    for (const auto& [id, points] : rss)
      for (const auto& p : points) csv << id << "," << p.t_s << "," << static_cast<long long>(p.rss) << "\n";
  }
  std::printf("\nchurn: %zu target ids, %zu alarms (%ld alarm messages), %ld Targets3D steps\n\n", target_ids.size(),
              alarm_ids.size(), alarm_messages, steps);
  const Table table = printTable(rss, ids, kStartInS + warmup);
  // Where a tracker's memory is: the heap held (used) and kept free, at the
  // warm-up's end and at the end, with its trims and dropped frames (the
  // backlogs) over the run.
  bool heading = false;
  for (const auto& [id, f] : figures) {
    if (!f.count("heap_used_bytes")) continue;
    if (!heading) std::printf("\n%-14s %22s %22s %7s %8s\n", "node", "heap used MiB", "heap free MiB", "trims", "dropped");
    heading = true;
    auto at = [&](const std::string& k) { return f.count(k) ? f.at(k) : 0.0; };
    std::printf("%-14s %10.1f -> %8.1f %10.1f -> %8.1f %7.0f %8.0f\n", id.c_str(), mib(at("heap_used_bytes@warmup")),
                mib(at("heap_used_bytes")), mib(at("heap_free_bytes@warmup")), mib(at("heap_free_bytes")), at("heap_trims"),
                at("dropped_frames"));
  }
  if (failure.empty()) failure = table.failure;
  const bool grows = table.grows;
  for (const auto& id : unclean) std::printf("note: %s did not stop cleanly within 10 s of SIGTERM\n", id.c_str());
  if (!failure.empty()) {
    std::printf("FAIL: %s\n", failure.c_str());
    return 1;
  }
  if (!keep) fs::remove_all(dir);
  return flags.isSet("strict") && grows ? 1 : 0;
}
