// The alarm core across a restart (Engine::restore, engine.hpp "Restart"):
// one engine runs until alarms are active, a new one is given those alarms
// (as the node's state file would) and steps on after a downtime. Each case
// can fail: a restored alarm that raised anew, kept a wrong id, stayed when
// its condition ended or ended while it held.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <functional>

#include "panoptes/alarm/engine.hpp"

namespace panoptes::alarm {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;
constexpr std::int64_t kStep = kSecond / 10;            // 10 Hz
constexpr std::int64_t kT0 = 1'765'000'000 * kSecond;  // Saturday 2025-12-06 05:46:40 UTC
constexpr std::int64_t kDown = 20 * kSecond;            // the node was away this long

// A 10 m square zone "lobby" from (0,0) to (10,10).
const char* kPlaces = R"(
  zones { id: "lobby" points { x: 0 y: 0 } points { x: 10 y: 0 } points { x: 10 y: 10 } points { x: 0 y: 10 } }
  tripwires { id: "door" a { x: 20 y: 10 } b { x: 20 y: 0 } }
  cameras { id: "cam1" } cameras { id: "cam2" }
)";

Engine make(const std::string& rules) {
  config::Site s;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(kPlaces + rules, &s)) << rules;
  auto made = Engine::create(s);
  EXPECT_TRUE(made.ok()) << (made.ok() ? "" : made.error().str());
  return std::move(*made);
}

Target at(std::uint64_t id, double x, double y, double vx = 0, double vy = 0) {
  Target t;
  t.id = id;
  t.position = {x, y, 0};
  t.velocity = {vx, vy, 0};
  t.cameras = {"cam1"};
  return t;
}

// Steps k = from .. from+n-1 at kT0 + offset + k * kStep.
std::vector<Alarm> run(Engine& e, std::int64_t offset, int from, int n, const std::function<Targets(int)>& targets,
                       const std::function<StepContext(std::int64_t)>& ctx = {}) {
  std::vector<Alarm> all;
  for (int k = from; k < from + n; ++k) {
    const std::int64_t t = kT0 + offset + k * kStep;
    for (Alarm& a : e.step(targets(k), t, ctx ? ctx(t) : StepContext{})) all.push_back(std::move(a));
  }
  return all;
}

std::vector<Alarm> of(const std::vector<Alarm>& all, const std::string& id, AlarmState s) {
  std::vector<Alarm> out;
  for (const auto& a : all)
    if (a.alarm_id == id && a.state == s) out.push_back(a);
  return out;
}
std::size_t count(const std::vector<Alarm>& all, AlarmState s) {
  std::size_t n = 0;
  for (const auto& a : all) n += a.state == s;
  return n;
}
const Alarm* activeOf(const Engine& e, std::uint64_t target) {
  static std::vector<Alarm> keep;
  keep = e.activeAlarms();
  for (const auto& a : keep)
    if (!a.target_ids.empty() && a.target_ids[0] == target) return &a;
  return nullptr;
}

TEST(AlarmRestore, AZoneAlarmStillTrueGoesOnWithItsIdAndOneThatEndedIsCleared) {
  const std::string rules = R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby"
                                       debounce_s: 0.5 cooldown_s: 5 hysteresis: 0.15 })";
  Engine before = make(rules);
  run(before, 0, 0, 30, [](int) { return Targets{at(7, 5, 5), at(8, 2, 2)}; });
  std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 2u);
  const Alarm a7 = *activeOf(before, 7), a8 = *activeOf(before, 8);
  ASSERT_GE(a7.update_count, 1u);

  // Restart: target 7 is still inside, target 8 walked out meanwhile.
  Engine after = make(rules);
  EXPECT_TRUE(after.restore(active).empty());
  EXPECT_EQ(after.activeAlarms().size(), 2u) << "restored alarms are active until judged";
  auto all = run(after, kDown, 0, 20, [](int) { return Targets{at(7, 5, 5), at(8, 30, 2)}; });
  EXPECT_EQ(count(all, AlarmState::Raised), 0u) << "a restored alarm raised anew";
  auto up7 = of(all, a7.alarm_id, AlarmState::Updated);
  ASSERT_FALSE(up7.empty()) << "target 7's alarm did not go on";
  EXPECT_EQ(up7[0].update_count, a7.update_count + 1) << "its update count goes on (idempotency keys)";
  EXPECT_EQ(up7[0].raised_time_ns, a7.raised_time_ns);
  EXPECT_EQ(up7[0].time_ns, kT0 + kDown) << "at the first step: the state downstream is refreshed at once";
  EXPECT_TRUE(of(all, a7.alarm_id, AlarmState::Cleared).empty());
  auto cl8 = of(all, a8.alarm_id, AlarmState::Cleared);
  ASSERT_EQ(cl8.size(), 1u) << "target 8's alarm, which ended during the downtime, is not cleared";
  EXPECT_EQ(cl8[0].time_ns, kT0 + kDown);
  EXPECT_NE(cl8[0].message.find("left the zone"), std::string::npos) << cl8[0].message;
  EXPECT_EQ(after.activeAlarms().size(), 1u);

  // Later target 7 leaves: its (restored) alarm is the one cleared.
  all = run(after, kDown, 20, 30, [](int k) { return Targets{at(7, k < 30 ? 5 : 30, 5)}; });
  EXPECT_EQ(of(all, a7.alarm_id, AlarmState::Cleared).size(), 1u);
  EXPECT_EQ(count(all, AlarmState::Raised), 0u);
}

TEST(AlarmRestore, TheZonesHysteresisHoldsAcrossTheRestart) {
  const std::string rules = R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby"
                                       debounce_s: 0.5 cooldown_s: 0 hysteresis: 0.5 })";
  Engine before = make(rules);
  run(before, 0, 0, 30, [](int) { return Targets{at(7, 9.9, 5)}; });
  const std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 1u);
  // 0.3 m outside the edge, within the 0.5 m hysteresis: still in, as it would be without the restart.
  Engine after = make(rules);
  after.restore(active);
  auto all = run(after, kDown, 0, 10, [](int) { return Targets{at(7, 10.3, 5)}; });
  EXPECT_EQ(count(all, AlarmState::Cleared), 0u);
  EXPECT_EQ(count(all, AlarmState::Updated), 1u);
  // 0.7 m out: it ends.
  all = run(after, kDown, 10, 1, [](int) { return Targets{at(7, 10.7, 5)}; });
  EXPECT_EQ(of(all, active[0].alarm_id, AlarmState::Cleared).size(), 1u);
}

TEST(AlarmRestore, AnAlarmWhoseTargetIsGoneIsClearedAfterTheGraceAndTicksDoNotJudgeIt) {
  const std::string rules = R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0.5 })";
  Engine before = make(rules);
  run(before, 0, 0, 30, [](int) { return Targets{at(9, 5, 5)}; });
  const std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 1u);
  Engine after = make(rules);
  after.restore(active);
  // Fusion silent at first: ticks only, which know no targets, judge nothing.
  for (int k = 0; k < 30; ++k) EXPECT_TRUE(after.tick(kT0 + kDown + k * kStep).empty());
  EXPECT_EQ(after.activeAlarms().size(), 1u);
  // Steps without target 9: within restore_grace_s (1 s) of the first it waits...
  const std::int64_t first = 30;
  auto all = run(after, kDown, first, 10, [](int) { return Targets{at(1, 50, 50)}; });
  EXPECT_TRUE(all.empty());
  EXPECT_EQ(after.activeAlarms().size(), 1u);
  // ...then it is cleared.
  all = run(after, kDown, first + 10, 1, [](int) { return Targets{at(1, 50, 50)}; });
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].alarm_id, active[0].alarm_id);
  EXPECT_EQ(all[0].state, AlarmState::Cleared);
  EXPECT_NE(all[0].message.find("target gone while the alarm node was down"), std::string::npos) << all[0].message;
  EXPECT_TRUE(after.activeAlarms().empty());
}

TEST(AlarmRestore, SpeedAndLoiteringGoOnWithTheirOwnThresholds) {
  const std::string rules = R"(
    rules { id: "run" kind: RULE_SPEED speed_mps: 2.5 hysteresis: 0.3 debounce_s: 0.5 }
    rules { id: "loiter" kind: RULE_LOITERING zone: "lobby" dwell_s: 2 debounce_s: 0 })";
  Engine before = make(rules);
  run(before, 0, 0, 40, [](int) { return Targets{at(5, 50, 50, 3.5, 0), at(6, 5, 5)}; });
  const std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 2u);
  const Alarm loiter = *activeOf(before, 6);
  Engine after = make(rules);
  after.restore(active);
  // 2.4 m/s: below 2.5 but above 2.5 - 0.3, so the running alarm goes on.
  auto all = run(after, kDown, 0, 5, [](int) { return Targets{at(5, 50, 50, 2.4, 0), at(6, 5, 5)}; });
  EXPECT_EQ(count(all, AlarmState::Raised), 0u);
  EXPECT_EQ(count(all, AlarmState::Cleared), 0u);
  ASSERT_EQ(count(all, AlarmState::Updated), 2u);
  // The dwell counts from the entry at kT0, across the downtime: 20 s at the first step.
  for (const auto& a : all) {
    if (a.alarm_id == loiter.alarm_id) {
      EXPECT_NEAR(a.evidence.value, 20.0, 1e-6);
    }
  }
  all = run(after, kDown, 5, 1, [](int) { return Targets{at(5, 50, 50, 2.0, 0), at(6, 5, 5)}; });
  ASSERT_EQ(count(all, AlarmState::Cleared), 1u);
  EXPECT_NE(all[0].message.find("slowed down"), std::string::npos);
}

TEST(AlarmRestore, CrowdingWaitsForAStepWithTargets) {
  const std::string rules = R"(rules { id: "crowd" kind: RULE_CROWDING zone: "lobby" max_count: 1
                                       hysteresis: 0 debounce_s: 0 })";
  Engine before = make(rules);
  run(before, 0, 0, 5, [](int) { return Targets{at(1, 2, 2), at(2, 3, 3)}; });
  const std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 1u);
  Engine after = make(rules);
  after.restore(active);
  EXPECT_TRUE(after.tick(kT0 + kDown).empty()) << "a tick knows no targets: no judgement";
  auto all = run(after, kDown, 1, 3, [](int) { return Targets{at(1, 2, 2), at(2, 3, 3)}; });
  EXPECT_EQ(count(all, AlarmState::Raised), 0u);
  EXPECT_EQ(count(all, AlarmState::Cleared), 0u);
  EXPECT_EQ(of(all, active[0].alarm_id, AlarmState::Updated).size(), 1u);
  all = run(after, kDown, 4, 1, [](int) { return Targets{at(1, 2, 2), at(2, 30, 3)}; });
  EXPECT_EQ(of(all, active[0].alarm_id, AlarmState::Cleared).size(), 1u);
}

TEST(AlarmRestore, ACameraStillSilentGoesOnAndOneSeenAgainIsCleared) {
  const std::string rules = R"(rules { id: "health" kind: RULE_CAMERA_HEALTH timeout_s: 3 debounce_s: 0 })";
  Engine before = make(rules);
  // Neither camera ever seen: both silent from the first step, raised at 3 s.
  for (int k = 0; k < 40; ++k) before.tick(kT0 + k * kStep);
  const std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 2u);
  Engine after = make(rules);
  after.restore(active);
  // After the restart cam1 reports again at once; cam2 stays silent. A fresh
  // engine would count both from its first step and clear both.
  std::vector<Alarm> all;
  for (int k = 0; k < 50; ++k) {
    const std::int64_t t = kT0 + kDown + k * kStep;
    StepContext ctx;
    ctx.cameras.push_back({"cam1", t});
    for (auto& a : after.tick(t, ctx)) all.push_back(a);
  }
  EXPECT_EQ(count(all, AlarmState::Raised), 0u);
  ASSERT_EQ(count(all, AlarmState::Cleared), 1u);
  for (const auto& a : all) {
    if (a.state == AlarmState::Cleared) {
      EXPECT_EQ(a.evidence.cameras.at(0), "cam1");
      EXPECT_EQ(a.time_ns, kT0 + kDown) << "cleared at the first tick that saw it";
    }
    if (a.state == AlarmState::Updated) {
      EXPECT_EQ(a.evidence.cameras.at(0), "cam2");
      EXPECT_GE(a.evidence.value, 20) << "cam2's silence counts from before the restart";
    }
  }
  EXPECT_EQ(after.activeAlarms().size(), 1u);
}

TEST(AlarmRestore, AlarmsNoRuleCanTakeAreClearedAtTheFirstStepWithAReason) {
  Engine before = make(R"(
    rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0 }
    rules { id: "run" kind: RULE_SPEED speed_mps: 2 })");
  run(before, 0, 0, 10, [](int) { return Targets{at(3, 5, 5, 3, 0)}; });
  std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 2u);
  Alarm bad_id = active[0];
  bad_id.alarm_id = "intrusion/lobby/123";  // a zone id where a target's cause belongs
  active.push_back(bad_id);
  // The site changed meanwhile: "run" is gone, "intrusion" is now a crowding rule.
  Engine after = make(R"(rules { id: "intrusion" kind: RULE_CROWDING zone: "lobby" max_count: 5 })");
  const auto notes = after.restore(active);
  ASSERT_EQ(notes.size(), 3u);
  EXPECT_NE(notes[0].find("is now crowding, was zone_intrusion"), std::string::npos) << notes[0];
  EXPECT_NE(notes[1].find("rule 'run' is no longer in the site"), std::string::npos) << notes[1];
  auto all = after.tick(kT0 + kDown);
  ASSERT_EQ(all.size(), 3u);
  for (const auto& a : all) {
    EXPECT_EQ(a.state, AlarmState::Cleared);
    EXPECT_EQ(a.message.rfind("ended (", 0), 0u) << a.message;
  }
  EXPECT_TRUE(after.tick(kT0 + kDown + kSecond).empty()) << "cleared once";
  EXPECT_TRUE(after.activeAlarms().empty());
}

TEST(AlarmRestore, ARuleOutsideItsScheduleAfterTheRestartClearsItsRestoredAlarms) {
  // kT0 is 05:46:40 UTC: a window 05:00-06:00 is open, 06:00-07:00 is not.
  Engine before = make(R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0
                                  schedule { start: "05:00" end: "06:00" } })");
  run(before, 0, 0, 10, [](int) { return Targets{at(3, 5, 5)}; });
  const std::vector<Alarm> active = before.activeAlarms();
  ASSERT_EQ(active.size(), 1u);
  Engine after = make(R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0
                                 schedule { start: "06:00" end: "07:00" } })");
  after.restore(active);
  auto all = after.tick(kT0 + kDown);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].state, AlarmState::Cleared);
  EXPECT_NE(all[0].message.find("outside schedule"), std::string::npos);
}

}  // namespace
}  // namespace panoptes::alarm
