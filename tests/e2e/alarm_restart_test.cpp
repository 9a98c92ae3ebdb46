// The alarm_node process killed (SIGKILL) while two alarms are active and
// started again on the same site and data_dir: the alarm whose condition
// still holds goes on under its id (no second RAISED; its update count goes
// on), the one whose condition ended during the downtime is CLEARED, on the
// bus and in the JSON-lines sink (through its outbox, with its idempotency
// key); once both are cleared, a participant that joins receives neither
// (disposed). The node on one vendor, the test's participants on the other.
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "support/bus_fixture.hpp"
#include "support/files.hpp"
#include "support/process.hpp"
#include "support/temp_dir.hpp"

namespace panoptes {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using testing::slurp;

struct VendorCase {
  bus::Vendor node;
  bus::Vendor others;
};
std::string caseName(const ::testing::TestParamInfo<VendorCase>& i) {
  auto n = [](bus::Vendor v) { return v == bus::Vendor::FastDds ? std::string("Fast") : std::string("Cyclone"); };
  return "Node" + n(i.param.node) + "Others" + n(i.param.others);
}

// Two zones far apart; no camera is needed for zone rules.
const char* kSite = R"(
cameras { id: "cam1" file { path: "unused.avi" } }
require_calibration: false
data_dir: "data"
zones { id: "lobby" points { x: 0 y: 0 } points { x: 4 y: 0 } points { x: 4 y: 4 } points { x: 0 y: 4 } }
zones { id: "hall" points { x: 20 y: 0 } points { x: 24 y: 0 } points { x: 24 y: 4 } points { x: 20 y: 4 } }
rules { id: "r_lobby" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0.2 cooldown_s: 1 }
rules { id: "r_hall" kind: RULE_ZONE_INTRUSION zone: "hall" debounce_s: 0.2 cooldown_s: 1 }
sinks { id: "log" log {} }
sinks { id: "file" jsonl { path: "alarms.jsonl" } }
)";

// The alarms of a JSON-lines file, one per complete line.
std::vector<msg::Alarm> readJsonl(const fs::path& p) {
  std::vector<msg::Alarm> out;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    msg::Alarm a;
    if (google::protobuf::util::JsonStringToMessage(line, &a).ok()) out.push_back(std::move(a));
  }
  return out;
}

class AlarmNodeRestart : public ::testing::TestWithParam<VendorCase> {};

TEST_P(AlarmNodeRestart, SigkillThenRestartGoesOnWithTrueAlarmsAndClearsEndedOnes) {
  const VendorCase& c = GetParam();
  const std::string partition = testing::uniquePartition();
  testing::TempDir dir("alarm_restart");
  const fs::path site_file = dir.path / "site.pbtxt";
  std::ofstream(site_file) << kSite;
  const fs::path jsonl = dir.path / "alarms.jsonl";
  const fs::path state = dir.path / "data" / "alarm_state" / (partition + "-test-alarm.state");

  auto others = testing::openParticipant(c.others, partition);
  bus::Publisher<msg::Targets3D> targets(*others, bus::Topic::Targets3D);
  bus::Subscriber<msg::Alarm> live(*others, bus::Topic::Alarms, {}, 4096);
  bus::Subscriber<msg::NodeStatus> status(*others, bus::Topic::Status, {}, 256);
  double disposed = 0;  // the node's alarms_disposed, from its last status
  auto readStatus = [&] {
    while (auto s = status.take()) {
      const auto& m = s->msg.metrics();
      if (s->msg.node_id() == "test-alarm" && m.count("alarms_disposed")) disposed = m.at("alarms_disposed");
    }
  };
  const std::vector<std::string> argv = {ALARM_NODE, "--config", site_file.string(), "--dds",
                                         std::string(bus::vendorName(c.node)), "--domain",
                                         std::to_string(testing::testDomain()), "--partition", partition,
                                         "--node-id", "test-alarm", "--log-level", "info"};

  // Target 7 in the lobby; target 8 in the hall, or 16 m beyond it.
  const std::int64_t born = wallNs() - 30 * kNsPerSecond;
  std::uint64_t step = 0;
  auto publishStep = [&](bool eight_in_hall, bool seven_in_lobby = true) {
    const std::int64_t now = wallNs();
    msg::Targets3D m;
    m.set_time_ns(now);
    m.set_step(++step);
    auto add = [&](std::uint64_t id, double x, double y) {
      auto* t = m.add_targets();
      t->set_global_id(id);
      t->mutable_position()->set_x(x);
      t->mutable_position()->set_y(y);
      t->add_cameras("cam1");
      t->set_state(msg::TARGET_CONFIRMED);
      t->set_first_seen_ns(born);
    };
    add(7, seven_in_lobby ? 2 : -10, 2);
    add(8, eight_in_hall ? 22 : 40, 2);
    targets.publish(m, "", now);
  };
  std::vector<msg::Alarm> heard;  // every alarm message, in order, with the index of the run it came in
  std::vector<int> run_of;
  int run = 1;
  auto listen = [&] {
    while (auto s = live.take()) {
      heard.push_back(std::move(s->msg));
      run_of.push_back(run);
    }
  };
  auto find = [&](const std::string& rule, msg::AlarmState st, int in_run) -> const msg::Alarm* {
    for (std::size_t i = 0; i < heard.size(); ++i)
      if (heard[i].rule_id() == rule && heard[i].state() == st && run_of[i] == in_run) return &heard[i];
    return nullptr;
  };
  // Steps at 10 Hz until `done` or `timeout`.
  auto stepUntil = [&](auto done, std::chrono::seconds timeout, bool eight_in_hall, bool seven_in_lobby = true) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      publishStep(eight_in_hall, seven_in_lobby);
      std::this_thread::sleep_for(100ms);
      listen();
      if (done()) return true;
    }
    return false;
  };

  // A damaged state file from some earlier life: the first run says so,
  // keeps it aside and starts empty.
  fs::create_directories(state.parent_path());
  // Magic, version 1, 100 bytes of state announced, a CRC, and 9 bytes.
  std::ofstream(state, std::ios::binary) << std::string("PXAS\x01\0\0\0\x64\0\0\0\0\0\0\0cut short", 25);

  // --- first run: both alarms raised, and updated at least once.
  std::string lobby_id, hall_id;
  {
    testing::Process node(argv, {}, (dir.path / "node-1.log").string());
    ASSERT_TRUE(stepUntil([&] { return find("r_lobby", msg::UPDATED, 1) && find("r_hall", msg::UPDATED, 1); }, 20s,
                          true))
        << "no RAISED and UPDATED of both rules within 20 s; node log:\n" << slurp(dir.path / "node-1.log");
    const std::string log1 = slurp(dir.path / "node-1.log");
    EXPECT_NE(log1.find("alarm state: " + state.string() + ": truncated: the header says"), std::string::npos)
        << log1;
    EXPECT_TRUE(fs::exists(state.string() + ".damaged"));
    lobby_id = find("r_lobby", msg::RAISED, 1)->alarm_id();
    hall_id = find("r_hall", msg::RAISED, 1)->alarm_id();
    ASSERT_TRUE(fs::exists(state)) << "no state file at " << state;
    node.signal(SIGKILL);
    const auto code = node.wait(5s);
    ASSERT_TRUE(code.has_value());
    EXPECT_EQ(*code, 128 + SIGKILL);
  }
  std::uint32_t lobby_updates = 0;
  for (const auto& a : heard)
    if (a.alarm_id() == lobby_id) lobby_updates = std::max(lobby_updates, a.update_count());

  // --- downtime, 2 s: target 8 leaves the hall; target 7 stays in the lobby.
  stepUntil([] { return false; }, 2s, false);
  run = 2;
  const std::size_t heard_before = heard.size();

  // --- second run: the lobby alarm goes on, the hall alarm is cleared.
  testing::Process node(argv, {}, (dir.path / "node-2.log").string());
  auto lobbyGoesOn = [&]() -> const msg::Alarm* {
    for (std::size_t i = heard_before; i < heard.size(); ++i)
      if (heard[i].alarm_id() == lobby_id && heard[i].state() == msg::UPDATED) return &heard[i];
    return nullptr;
  };
  auto hallCleared = [&] {
    for (std::size_t i = heard_before; i < heard.size(); ++i)
      if (heard[i].alarm_id() == hall_id && heard[i].state() == msg::CLEARED) return true;
    return false;
  };
  const auto restarted = std::chrono::steady_clock::now();
  ASSERT_TRUE(stepUntil([&] { return lobbyGoesOn() && hallCleared(); }, 20s, false))
      << "after the restart: lobby alarm went on " << (lobbyGoesOn() != nullptr) << ", hall alarm cleared "
      << hallCleared() << "; node log:\n"
      << slurp(dir.path / "node-2.log");
  const double reconcile_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - restarted).count();
  std::printf("restart to both reconciled on the bus: %.2f s\n", reconcile_s);
  EXPECT_EQ(lobbyGoesOn()->update_count(), lobby_updates + 1) << "the update count (idempotency keys) goes on";
  EXPECT_EQ(lobbyGoesOn()->raised_time_ns(), find("r_lobby", msg::RAISED, 1)->raised_time_ns());
  EXPECT_EQ(find("r_lobby", msg::RAISED, 2), nullptr) << "a second RAISED for the lobby after the restart";
  EXPECT_EQ(find("r_hall", msg::RAISED, 2), nullptr) << "a RAISED for the hall after the restart";
  EXPECT_NE(slurp(dir.path / "node-2.log").find("2 active alarm(s) to reconcile"), std::string::npos)
      << slurp(dir.path / "node-2.log");

  // The JSON-lines sink: the hall's CLEARED under its key; one RAISED key per alarm.
  auto fileHas = [&](const std::string& key) {
    for (const auto& a : readJsonl(jsonl))
      if (a.idempotency_key() == key) return true;
    return false;
  };
  ASSERT_TRUE(testing::waitUntil([&] { return fileHas(hall_id + "/CLEARED"); }, 10s))
      << "no " << hall_id << "/CLEARED in " << jsonl << ":\n" << slurp(jsonl);
  std::set<std::string> raised_ids;
  for (const auto& a : readJsonl(jsonl))
    if (a.state() == msg::RAISED) raised_ids.insert(a.alarm_id());
  EXPECT_EQ(raised_ids, (std::set<std::string>{lobby_id, hall_id})) << slurp(jsonl);
  EXPECT_TRUE(fileHas(lobby_id + "/UPDATED/" + std::to_string(lobby_updates + 1)));

  // Target 7 leaves: the restored alarm is the one cleared.
  ASSERT_TRUE(stepUntil(
      [&] {
        for (std::size_t i = heard_before; i < heard.size(); ++i)
          if (heard[i].alarm_id() == lobby_id && heard[i].state() == msg::CLEARED) return true;
        return false;
      },
      10s, false, false))
      << "no CLEARED of " << lobby_id;
  EXPECT_EQ(find("r_lobby", msg::RAISED, 2), nullptr);

  // Nothing left on the topic for a participant that joins once the node
  // has disposed both (its status, 1 Hz; a joiner matched before the
  // dispose would rightly get the CLEARED).
  EXPECT_TRUE(stepUntil(
      [&] {
        readStatus();
        return disposed >= 2;
      },
      10s, false, false))
      << "the node reports " << disposed << " alarm(s) disposed, not 2";
  auto late = testing::openParticipant(c.others, partition);
  bus::Subscriber<msg::Alarm> after(*late, bus::Topic::Alarms);
  ASSERT_TRUE(testing::waitUntil([&] { return after.matchedWriters() > 0; })) << "the node's writer not matched";
  std::map<std::string, msg::AlarmState> seen;
  stepUntil(
      [&] {
        while (auto s = after.take()) seen[s->msg.alarm_id()] = s->msg.state();
        return false;
      },
      2s, false, false);
  EXPECT_TRUE(seen.empty()) << "a participant joining after both clears got " << seen.size() << " alarm(s), first "
                            << (seen.empty() ? "" : seen.begin()->first);

  EXPECT_FALSE(fs::exists(state)) << "nothing active: the state file goes";

  node.signal(SIGTERM);
  const auto code = node.wait(5s);
  ASSERT_TRUE(code.has_value()) << "alarm_node did not exit within 5 s of SIGTERM";
  EXPECT_EQ(*code, 0);
}

const VendorCase kCases[] = {
    {bus::Vendor::FastDds, bus::Vendor::CycloneDds},
    {bus::Vendor::CycloneDds, bus::Vendor::FastDds},
};
INSTANTIATE_TEST_SUITE_P(Vendors, AlarmNodeRestart, ::testing::ValuesIn(kCases), caseName);

}  // namespace
}  // namespace panoptes
