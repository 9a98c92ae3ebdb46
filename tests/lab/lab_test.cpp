// Several hosts: deploy/lab.sh builds camhost1, camhost2, trackhost and
// corehost as network namespaces on a bridge, runs the ten nodes spread over
// them on the standard scenario and records what the monitor and a status
// observer on corehost saw. These tests run it and check the records: every
// node on its host RUNNING, fusion fed by all four cameras across the
// bridge, the scenario's alarms raised, a host's link taken down and brought
// back, the Fast DDS discovery server, and nothing left afterwards.
// Needs root (ip netns); CI runs as root.
#include <google/protobuf/util/json_util.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "support/process.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;

// Where each node of the lab runs (deploy/lab.sh).
const std::map<std::string, std::string> kNodeHost = {
    {"fusion", "corehost"},           {"alarm", "corehost"},
    {"tracker-cam1", "trackhost"},    {"tracker-cam2", "trackhost"},
    {"tracker-cam3", "trackhost"},    {"tracker-cam4", "trackhost"},
    {"camera-cam1", "camhost1"},      {"camera-cam2", "camhost1"},
    {"camera-cam3", "camhost2"},      {"camera-cam4", "camhost2"},
};
const char* const kCameras[] = {"cam1", "cam2", "cam3", "cam4"};

std::string command(const std::string& cmd) {
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[4096];
    while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
    pclose(p);
  }
  return out;
}

std::vector<std::string> lines(const std::string& path) {
  std::vector<std::string> v;
  std::ifstream in(path);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) v.push_back(l);
  return v;
}

template <class Msg>
bool parseJson(const std::string& json, Msg* m) {
  google::protobuf::util::JsonParseOptions o;
  o.ignore_unknown_fields = true;
  return google::protobuf::util::JsonStringToMessage(json, m, o).ok();
}

// "{"<prefix>" + JSON + "}": the JSON.
std::string inner(const std::string& line, const std::string& prefix) {
  const auto at = line.find(prefix);
  if (at == std::string::npos || line.back() != '}') return "";
  const auto from = at + prefix.size();
  return line.substr(from, line.size() - 1 - from);
}

struct Fault {
  std::string host;
  Nanos down_ns = 0, up_ns = 0;
};
struct Link {
  double rx_mbps = 0, tx_mbps = 0;
};

struct LabRun {
  int exit_code = -1;
  std::string dir;
  Nanos start_ns = 0;
  std::vector<msg::Targets3D> targets;  // in the order the monitor received them
  std::vector<msg::Alarm> alarms;
  std::vector<msg::NodeStatus> status;   // in receive order
  std::vector<Fault> faults;
  std::map<std::string, Link> links;
  std::map<std::string, std::string> multicast;  // host: groups joined on its link
  std::string nodes;                     // nodes.tsv, for messages
};

std::set<std::string> labNamespaces() {
  std::set<std::string> s;
  std::istringstream in(command("ip netns list 2>/dev/null"));
  for (std::string name, rest; in >> name && std::getline(in, rest);)
    if (name.rfind("panlab-", 0) == 0) s.insert(name);
  return s;
}
std::string rootLinks() { return command("ip -o link show 2>/dev/null | awk -F': ' '{print $2}' | sort"); }

// Runs deploy/lab.sh with `args` for `seconds` of the scenario; fills `run`
// from what it wrote. Fatal failures (no root, the script hanging) end the
// test; the caller checks the rest.
void runLab(const std::string& name, double seconds, std::vector<std::string> args, LabRun& run) {
  ASSERT_EQ(geteuid(), 0u) << "the lab tests need root: deploy/lab.sh creates network namespaces with `ip netns` "
                              "(CI runs as root; run ctest as root or with sudo)";
  ASSERT_EQ(std::system("ip netns list >/dev/null 2>&1"), 0) << "`ip netns` is not available (iproute2)";
  const std::string links_before = rootLinks();
  run.dir = ::testing::TempDir() + "/lab-" + name + "-" + std::to_string(getpid());
  std::vector<std::string> argv = {"/bin/bash", LAB_SCRIPT, "--build-dir", BUILD_DIR, "--out", run.dir,
                                   "--seconds", std::to_string(static_cast<int>(seconds))};
  argv.insert(argv.end(), args.begin(), args.end());
  {
    testing::Process lab(argv, {}, run.dir + ".log");
    // Setup, 10 s lead before frame 0, the scenario, stopping and teardown.
    auto code = lab.wait(std::chrono::seconds(static_cast<int>(seconds) + 60));
    if (!code) {
      lab.signal(SIGTERM);  // its trap stops the nodes and removes the lab
      code = lab.wait(30s);
      FAIL() << "deploy/lab.sh did not finish in time; its output: " << run.dir << ".log";
    }
    run.exit_code = *code;
  }
  EXPECT_EQ(run.exit_code, 0) << "deploy/lab.sh failed; its output: " << run.dir << ".log\n"
                              << command("tail -n 25 '" + run.dir + ".log'");
  // Nothing is left: no namespace of the lab, no new link in ours.
  EXPECT_TRUE(labNamespaces().empty()) << "namespaces left: " << command("ip netns list");
  EXPECT_EQ(rootLinks(), links_before) << "links in the root namespace changed";

  std::ifstream(run.dir + "/start_ns") >> run.start_ns;
  ASSERT_GT(run.start_ns, 0) << "no start_ns in " << run.dir;
  for (const auto& l : lines(run.dir + "/record.jsonl")) {
    if (l.rfind("{\"targets3d\":", 0) == 0) {
      msg::Targets3D m;
      ASSERT_TRUE(parseJson(inner(l, "{\"targets3d\":"), &m)) << l.substr(0, 200);
      run.targets.push_back(std::move(m));
    } else if (l.rfind("{\"alarm\":", 0) == 0) {
      msg::Alarm m;
      ASSERT_TRUE(parseJson(inner(l, "{\"alarm\":"), &m)) << l.substr(0, 200);
      run.alarms.push_back(std::move(m));
    }
  }
  for (const auto& l : lines(run.dir + "/status.jsonl")) {
    msg::NodeStatus m;
    ASSERT_TRUE(parseJson(inner(l, ",\"msg\":"), &m)) << l.substr(0, 200);
    run.status.push_back(std::move(m));
  }
  for (const auto& l : lines(run.dir + "/faults.jsonl")) {
    Fault f;
    char host[64] = {};
    long long down = 0, up = 0;
    ASSERT_EQ(std::sscanf(l.c_str(), "{\"host\":\"%63[^\"]\",\"down_ns\":%lld,\"up_ns\":%lld}", host, &down, &up), 3) << l;
    f.host = host;
    f.down_ns = down;
    f.up_ns = up;
    run.faults.push_back(f);
  }
  for (const auto& l : lines(run.dir + "/links.tsv")) {
    std::istringstream in(l);
    std::string host, address;
    double rx = 0, tx = 0, rx_mbps = 0, tx_mbps = 0;
    if (in >> host >> address >> rx >> tx >> rx_mbps >> tx_mbps) run.links[host] = {rx_mbps, tx_mbps};
  }
  for (const auto& l : lines(run.dir + "/multicast.tsv")) {
    const auto tab = l.find('\t');
    run.multicast[l.substr(0, tab)] = tab == std::string::npos ? "" : l.substr(tab + 1);
  }
  run.nodes = command("cat '" + run.dir + "/nodes.tsv'");
  std::printf("lab %s: %zu Targets3D, %zu alarm messages, %zu status messages; links (MB/s in/out):", name.c_str(),
              run.targets.size(), run.alarms.size(), run.status.size());
  for (const auto& [h, l] : run.links) std::printf(" %s %.1f/%.1f", h.c_str(), l.rx_mbps, l.tx_mbps);
  std::printf("\n");
}

// Every node reported RUNNING at least once, from the host it was put on.
void expectEveryNodeRunningOnItsHost(const LabRun& run) {
  for (const auto& [node, host] : kNodeHost) {
    bool running = false;
    std::set<std::string> hosts;
    for (const auto& s : run.status) {
      if (s.node_id() != node) continue;
      hosts.insert(s.host());
      if (s.state() == msg::RUNNING && s.host() == host) running = true;
    }
    EXPECT_TRUE(running) << node << " never reported RUNNING from " << host << " (seen from "
                         << (hosts.empty() ? std::string("nowhere") : *hosts.begin()) << "); nodes:\n" << run.nodes;
  }
}

bool used(const msg::Targets3D& t, const std::string& camera) {
  return std::any_of(t.cameras().begin(), t.cameras().end(),
                     [&](const msg::CameraTiming& c) { return c.camera_id() == camera && c.used(); });
}
int confirmedTargets(const msg::Targets3D& t) {
  return static_cast<int>(std::count_if(t.targets().begin(), t.targets().end(), [](const msg::Target3D& x) {
    return x.state() == msg::TARGET_CONFIRMED || x.state() == msg::TARGET_COASTING;
  }));
}

// Fusion published 3-D targets, and each camera fed most of its steps
// (after the first 2 s of the scenario, while the background models warm up).
void expectTargetsFromAllCameras(const LabRun& run, double seconds) {
  long steps = 0, with_targets = 0, all_four = 0;
  std::map<std::string, long> per_camera;
  for (const auto& t : run.targets) {
    if (t.time_ns() < run.start_ns + 2 * kNsPerSecond) continue;
    ++steps;
    if (confirmedTargets(t) > 0) ++with_targets;
    int n = 0;
    for (const char* c : kCameras)
      if (used(t, c)) { ++per_camera[c]; ++n; }
    if (n == 4) ++all_four;
  }
  std::printf("fusion: %ld steps after warm-up, %ld with targets, %ld fed by all 4 cameras\n", steps, with_targets, all_four);
  // Fusion steps at 15 Hz; 5 Hz is far below what a working lab does even on
  // a loaded machine, and far above a stalled one.
  EXPECT_GT(steps, static_cast<long>((seconds - 2) * 5)) << "too few Targets3D steps";
  EXPECT_GT(with_targets, steps / 2) << "Targets3D were published without targets";
  EXPECT_GT(all_four, 0) << "no step used all four cameras";
  // Each camera's tracks reach fusion across the bridge and are used in a
  // good share of the steps (a camera cut off is used in none; how well
  // the cameras stay in step is tests/e2e/pipeline_test's business).
  for (const char* c : kCameras)
    EXPECT_GT(per_camera[c], steps / 4) << "fusion used " << c << " in " << per_camera[c] << " of " << steps << " steps";
}

// No node joined a multicast group (the profiles use unicast only; the
// all-hosts group 224.0.0.1 every interface is in is left out by lab.sh).
void expectNoMulticast(const LabRun& run) {
  EXPECT_EQ(run.multicast.size(), 4u) << "multicast.tsv should list the four hosts";
  for (const auto& [host, groups] : run.multicast)
    EXPECT_EQ(groups.find_first_not_of(' '), std::string::npos) << host << " joined multicast group(s): " << groups;
}

// How far into the scenario the run got: the capture time of the last 3-D
// step the monitor received. A lab that keeps up with its cameras gets to
// within the monitor's last second of the window.
double coveredSeconds(const LabRun& run) {
  return run.targets.empty() ? 0 : toSeconds(run.targets.back().time_ns() - run.start_ns);
}

// Each expected event of the scenario that the run covered raised its alarm,
// as in tests/e2e/pipeline_test.cpp (its rule's debounce plus a margin: 3 s).
void expectAlarms(const LabRun& run) {
  const double until_s = coveredSeconds(run) - 0.5;  // 0.5 s: alarm node to monitor
  std::string error;
  auto world = sim::World::create(sim::standardScenario(), &error);
  ASSERT_TRUE(world) << error;
  int expected = 0, found = 0;
  for (const auto& e : world->expectedEvents()) {
    if (e.rule_id.empty() || e.kind == "zone_exit" || e.time_s + 3.0 > until_s) continue;
    ++expected;
    const Nanos at = run.start_ns + fromSeconds(e.time_s);
    const bool hit = std::any_of(run.alarms.begin(), run.alarms.end(), [&](const msg::Alarm& a) {
      return a.rule_id() == e.rule_id && a.state() == msg::RAISED && a.time_ns() > at - kNsPerSecond &&
             a.time_ns() < at + 3 * kNsPerSecond;
    });
    if (hit) ++found;
    else std::printf("missed: %s %s walker %u at %.2f s\n", e.kind.c_str(), e.rule_id.c_str(), e.walker_id, e.time_s);
  }
  std::printf("alarms: %d of %d expected events up to %.1f s raised their alarm\n", found, expected, until_s);
  ASSERT_GE(expected, 3) << "the window holds too few expected events to check";
  EXPECT_GE(found, expected - 1) << "at most one expected alarm may be missed (tracker output is not ground truth)";
}

// The scenario's frames travelled over the bridge, not through shared memory:
// each camera host sent at least a frame's worth per camera per second.
void expectFramesOnTheWire(const LabRun& run) {
  for (const char* h : {"camhost1", "camhost2"}) {
    ASSERT_TRUE(run.links.count(h)) << "no traffic figures for " << h;
    EXPECT_GT(run.links.at(h).tx_mbps, 2 * 0.92) << h << " sent less than one 640x480 frame per second per camera";
  }
}

// Fusion kept up with the cameras across the bridge: the last step received
// was captured at most 3 s before the monitor stopped (it stops 1 s after the
// window; the local demo's latency to 3-D is ~50 ms).
void expectKeptUp(const LabRun& run, double seconds) {
  const double covered = coveredSeconds(run);
  std::printf("the last 3-D step received was captured %.1f s into the scenario (window %.0f s)\n", covered, seconds);
  EXPECT_GT(covered, seconds - 2) << "fusion fell behind real time";
}

// The scenario's first expected events (a tripwire crossing at 7.9 s, two
// zone entries at 9.3 s) fall in the first 24 s; a longer window adds none
// before 26 s and costs CI time.
constexpr double kUnicastSeconds = 24;

TEST(Lab, UnicastPeersSpreadOverFourHosts) {
  LabRun run;
  ASSERT_NO_FATAL_FAILURE(runLab("unicast", kUnicastSeconds, {"--discovery", "unicast"}, run));
  expectEveryNodeRunningOnItsHost(run);
  expectTargetsFromAllCameras(run, kUnicastSeconds);
  expectFramesOnTheWire(run);
  expectNoMulticast(run);
  expectKeptUp(run, kUnicastSeconds);
  expectAlarms(run);
}

TEST(Lab, CameraHostLinkDownAndBack) {
  constexpr double kSeconds = 20, kAt = 10, kFor = 3;
  LabRun run;
  ASSERT_NO_FATAL_FAILURE(runLab("linkfault", kSeconds, {"--link-fault", "camhost2:10:3"}, run));
  ASSERT_EQ(run.faults.size(), 1u) << "the fault was not recorded";
  const Fault& f = run.faults[0];
  EXPECT_EQ(f.host, "camhost2");
  // When lab.sh did it (`ip link set` took up to 1.4 s on a loaded machine);
  // the checks below use the recorded times.
  EXPECT_GT(toSeconds(f.up_ns - f.down_ns), kFor - 0.1);
  EXPECT_LT(toSeconds(f.up_ns - f.down_ns), kFor + 2);
  EXPECT_GT(toSeconds(f.down_ns - run.start_ns), kAt - 0.1);
  EXPECT_LT(toSeconds(f.down_ns - run.start_ns), kAt + 3);
  // Every node kept running through it (lab.sh exits 1 otherwise, and says
  // which), and reported RUNNING at some point.
  expectEveryNodeRunningOnItsHost(run);

  // Fusion, on corehost, lost cam3 and cam4 while camhost2 was cut off and
  // kept stepping on cam1 and cam2: its status said so.
  int degraded_while_down = 0;
  Nanos back_ns = 0;  // first fusion status after the link came back with all 4 cameras
  for (const auto& s : run.status) {
    if (s.node_id() != "fusion") continue;
    const auto used = s.metrics().find("cameras_used");
    const double n = used == s.metrics().end() ? 0 : used->second;
    // From 1 s after the cut (frames in flight, one status period) to the end.
    if (s.time_ns() > f.down_ns + kNsPerSecond && s.time_ns() <= f.up_ns && n == 2 &&
        s.detail().find("cam3") != std::string::npos && s.detail().find("cam4") != std::string::npos)
      ++degraded_while_down;
    if (s.time_ns() > f.up_ns && n == 4 && !back_ns) back_ns = s.time_ns();
  }
  EXPECT_GT(degraded_while_down, 0) << "no fusion status said cam3 and cam4 were missing while camhost2 was down";
  ASSERT_GT(back_ns, 0) << "fusion never had all four cameras again after camhost2 came back";
  std::printf("fusion had all four cameras again %.1f s after camhost2's link came up\n", toSeconds(back_ns - f.up_ns));
  // Frames flow as soon as the link is up (no rediscovery: 3 s is well
  // inside every lease); the status is published once a second.
  EXPECT_LT(back_ns - f.up_ns, fromSeconds(5)) << "fusion took too long to get cam3 and cam4 back";

  // The same in the 3-D steps: a run of steps without cam3 and cam4 (but
  // with cam1 and cam2) about as long as the fault, then all four again.
  double gap_s = 0, longest_s = 0;
  Nanos gap_start = 0;
  bool all_after = false;
  for (const auto& t : run.targets) {
    const bool lost = !used(t, "cam3") && !used(t, "cam4") && used(t, "cam1") && used(t, "cam2");
    if (lost) {
      if (!gap_start) gap_start = t.time_ns();
      gap_s = toSeconds(t.time_ns() - gap_start);
      longest_s = std::max(longest_s, gap_s);
    } else {
      gap_start = 0;
      if (longest_s > 1 && used(t, "cam3") && used(t, "cam4")) all_after = true;
    }
  }
  std::printf("3-D steps without cam3 and cam4: longest run %.1f s (link down %.1f s)\n", longest_s, kFor);
  EXPECT_GT(longest_s, kFor - 1) << "fusion kept using cam3 and cam4 while their host was cut off";
  EXPECT_LT(longest_s, kFor + 3) << "cam3 and cam4 stayed out of the steps long after the link came back";
  EXPECT_TRUE(all_after) << "no step used cam3 and cam4 again after the fault";
  // The camera nodes of camhost2 were heard from again.
  for (const std::string cam : {"camera-cam3", "camera-cam4"})
    EXPECT_TRUE(std::any_of(run.status.begin(), run.status.end(),
                            [&](const msg::NodeStatus& s) { return s.node_id() == cam && s.time_ns() > f.up_ns; }))
        << cam << " was not heard from after the link came back";
}

TEST(Lab, FastDdsDiscoveryServer) {
  constexpr double kSeconds = 12;
  LabRun run;
  ASSERT_NO_FATAL_FAILURE(runLab("server", kSeconds, {"--discovery", "server"}, run));
  expectEveryNodeRunningOnItsHost(run);
  expectTargetsFromAllCameras(run, kSeconds);
  // Fast DDS to Fast DDS across hosts: shared memory must not carry them.
  expectFramesOnTheWire(run);
  // (Discovery-server clients still join the default multicast group:
  // fastdds-discovery-server.xml says why.)
  expectKeptUp(run, kSeconds);
}

}  // namespace
}  // namespace panoptes
