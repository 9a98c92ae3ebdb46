// The alarm core on small scripted tracks (10 Hz steps, world metres).
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "panoptes/alarm/engine.hpp"
#include "panoptes/alarm/geometry.hpp"
#include "panoptes/alarm/schedule.hpp"

namespace panoptes::alarm {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;
constexpr std::int64_t kStep = kSecond / 10;       // 10 Hz
constexpr std::int64_t kT0 = 1'765'000'000 * kSecond;  // Saturday 2025-12-06 05:46:40 UTC

// A 10 m square zone "lobby" from (0,0) to (10,10) and a tripwire "door"
// from (20,0) to (20,10): moving +x crosses it from left to right = A_TO_B.
const char* kPlaces = R"(
  zones { id: "lobby" points { x: 0 y: 0 } points { x: 10 y: 0 } points { x: 10 y: 10 } points { x: 0 y: 10 } }
  tripwires { id: "door" a { x: 20 y: 10 } b { x: 20 y: 0 } }
)";

config::Site site(const std::string& rules) {
  config::Site s;
  const bool ok = google::protobuf::TextFormat::ParseFromString(kPlaces + rules, &s);
  EXPECT_TRUE(ok) << rules;
  return s;
}

Expected<Engine> engine(const std::string& rules, EngineOptions options = {}) {
  return Engine::create(site(rules), options);
}

// ASSERT_TRUE(built(e)): the factory made an engine; else the test stops
// here with what it refused.
testing::AssertionResult built(const Expected<Engine>& made) {
  if (made.ok()) return testing::AssertionSuccess();
  return testing::AssertionFailure() << "Engine::create refused the site: " << made.error().str();
}

Target at(std::uint64_t id, double x, double y, double vx = 0, double vy = 0) {
  Target t;
  t.id = id;
  t.position = {x, y, 0};
  t.velocity = {vx, vy, 0};
  t.cameras = {"cam1"};
  return t;
}

// Steps `n` times from step index `from`; `targets(k)` gives step k's input.
// Returns every alarm message in order.
std::vector<Alarm> run(Engine& e, int from, int n, const std::function<Targets(int)>& targets,
                            const StepContext& ctx = {}) {
  std::vector<Alarm> all;
  for (int k = from; k < from + n; ++k) {
    for (Alarm& a : e.step(targets(k), kT0 + k * kStep, ctx)) all.push_back(std::move(a));
  }
  return all;
}

std::vector<Alarm> withState(const std::vector<Alarm>& all, AlarmState s) {
  std::vector<Alarm> out;
  for (const auto& a : all) {
    if (a.state == s) out.push_back(a);
  }
  return out;
}

double seconds(std::int64_t t) { return static_cast<double>(t - kT0) / kSecond; }

TEST(AlarmEngine, CreateRefusesWhatTheSiteChecksRefuse) {
  // The site checks are config::checkAlarmRules' (tests/unit/common/config_test.cpp):
  // the factory runs them, and names the first problem's field and every problem.
  auto made = Engine::create(site(R"(
    rules { id: "a" kind: RULE_ZONE_INTRUSION zone: "nowhere" }
    rules { id: "b" kind: RULE_TRIPWIRE tripwire: "gate" }
    rules { id: "b" kind: RULE_LOITERING zone: "lobby" severity: "loud" }
    rules { id: "c" kind: RULE_SPEED schedule { start: "25:00" end: "07:00" } }
    rules { id: "d" kind: RULE_CROWDING }
    zones { id: "tiny" points { x: 0 y: 0 } points { x: 1 y: 0 } }
  )"));
  ASSERT_FALSE(made.ok());
  EXPECT_EQ(made.error().field, "zones[1].points");
  for (const char* problem : {"zone 'tiny' needs at least 3 points", "; rules[0].zone: unknown zone 'nowhere'",
                              "; rules[1].tripwire: unknown tripwire 'gate'", "; rules[2].id: duplicate rule id 'b'",
                              "; rules[2].severity: must be info, warning or critical",
                              "; rules[3].schedule[0].start: must be HH:MM",
                              "; rules[4].zone: rule 'd' needs a zone"}) {
    EXPECT_NE(made.error().message.find(problem), std::string::npos) << problem << " in " << made.error().str();
  }
  auto options = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby" })",
                        EngineOptions{.update_period_s = 0});
  ASSERT_FALSE(options.ok());
  EXPECT_EQ(options.error().field, "options");
}

TEST(AlarmZone, EnterAndLeaveRaisesAfterDebounceAndClears) {
  auto e = engine(R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby"
                            debounce_s: 0.5 cooldown_s: 5 hysteresis: 0.15 })");
  ASSERT_TRUE(built(e));
  // Walks along y = 5 at 1 m/s from x = -2 to x = 14: inside from x = 0
  // (step 20, t = 2.0 s) until more than 0.15 m beyond x = 10 (x = 10.2, step 122).
  auto all = run(*e, 0, 160, [](int k) { return Targets{at(7, -2 + 0.1 * k, 5, 1, 0)}; });
  auto raised = withState(all, AlarmState::Raised);
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(raised.size(), 1u);
  ASSERT_EQ(cleared.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 2.5, 1e-9);  // entered at 2.0 + debounce
  EXPECT_NEAR(seconds(cleared[0].time_ns), 12.2, 1e-9);       // x = 10.2 > 10 + hysteresis
  EXPECT_EQ(raised[0].rule_kind, "zone_intrusion");
  EXPECT_EQ(raised[0].zone_id, "lobby");
  EXPECT_EQ(raised[0].severity, Severity::Warning);
  ASSERT_EQ(raised[0].target_ids.size(), 1u);
  EXPECT_EQ(raised[0].target_ids[0], 7u);
  ASSERT_EQ(raised[0].evidence.cameras.size(), 1u);
  EXPECT_EQ(raised[0].evidence.cameras[0], "cam1");
  ASSERT_TRUE(raised[0].where);
  EXPECT_NEAR(raised[0].where->x, 0.5, 1e-9);
  // Stable id across the updates and the clear.
  for (const auto& a : all) EXPECT_EQ(a.alarm_id, raised[0].alarm_id);
  EXPECT_EQ(raised[0].alarm_id, "intrusion/t7/" + std::to_string(kT0 + 25 * kStep));
  EXPECT_TRUE(e->activeAlarms().empty());
}

TEST(AlarmZone, UpdatesAreRateLimitedAndCounted) {
  auto e = engine(R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0 })");
  ASSERT_TRUE(built(e));
  // Standing inside for 5 s at 10 Hz: one RAISED then one UPDATED per second.
  auto all = run(*e, 0, 51, [](int) { return Targets{at(1, 5, 5)}; });
  auto updated = withState(all, AlarmState::Updated);
  ASSERT_EQ(updated.size(), 5u);
  for (std::size_t i = 0; i < updated.size(); ++i) {
    EXPECT_EQ(updated[i].update_count, i + 1);
    EXPECT_NEAR(seconds(updated[i].time_ns), 1.0 * static_cast<double>(i + 1), 1e-9);
  }
  ASSERT_EQ(e->activeAlarms().size(), 1u);
  EXPECT_EQ(e->activeAlarms()[0].state, AlarmState::Updated);
}

TEST(AlarmZone, FlickerShorterThanDebounceRaisesNothing) {
  auto e = engine(R"(rules { id: "intrusion" kind: RULE_ZONE_INTRUSION zone: "lobby"
                            debounce_s: 0.5 hysteresis: 0 })");
  ASSERT_TRUE(built(e));
  // Inside for 0.4 s (steps 10..13), then well outside.
  auto all = run(*e, 0, 40, [](int k) {
    return Targets{k >= 10 && k < 14 ? at(1, 5, 5) : at(1, -5, 5)};
  });
  EXPECT_TRUE(all.empty());
}

TEST(AlarmZone, HysteresisAtTheEdgeKeepsOneAlarm) {
  // A target that wobbles 5 cm around the edge x = 0 every step.
  auto wobble = [](int k) { return Targets{at(1, k % 2 == 0 ? 0.05 : -0.05, 5)}; };
  auto steady = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby"
                                 debounce_s: 0 cooldown_s: 0 hysteresis: 0.1 })");
  ASSERT_TRUE(built(steady));
  auto all = run(*steady, 0, 40, wobble);
  EXPECT_EQ(withState(all, AlarmState::Raised).size(), 1u);
  EXPECT_TRUE(withState(all, AlarmState::Cleared).empty());
  // Without hysteresis the same wobble raises and clears at every step.
  auto jumpy = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby"
                                debounce_s: 0 cooldown_s: 0 hysteresis: 0 })");
  ASSERT_TRUE(built(jumpy));
  EXPECT_EQ(withState(run(*jumpy, 0, 40, wobble), AlarmState::Raised).size(), 20u);
}

TEST(AlarmZone, CooldownSuppressesAQuickReentry) {
  auto e = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby"
                            debounce_s: 0 cooldown_s: 3 hysteresis: 0 })");
  ASSERT_TRUE(built(e));
  // In for 1 s, out for 1 s (cleared at 1.0 s), back in from 2.0 s and stays.
  auto all = run(*e, 0, 60, [](int k) {
    return Targets{k < 10 || k >= 20 ? at(1, 5, 5) : at(1, -5, 5)};
  });
  auto raised = withState(all, AlarmState::Raised);
  ASSERT_EQ(raised.size(), 2u);
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 0.0, 1e-9);
  // Cleared at 1.0 s; nothing new before 1.0 + 3 s of cooldown, then the
  // target is still inside, so it raises with a new id.
  EXPECT_NEAR(seconds(raised[1].raised_time_ns), 4.0, 1e-9);
  EXPECT_NE(raised[0].alarm_id, raised[1].alarm_id);
}

TEST(AlarmTripwire, CrossingsInEachDirection) {
  auto e = engine(R"(
    rules { id: "in" kind: RULE_TRIPWIRE tripwire: "door" direction: A_TO_B debounce_s: 0.3 cooldown_s: 0 }
    rules { id: "out" kind: RULE_TRIPWIRE tripwire: "door" direction: B_TO_A debounce_s: 0.3 cooldown_s: 0 }
    rules { id: "any" kind: RULE_TRIPWIRE tripwire: "door" debounce_s: 0.3 cooldown_s: 0 })");
  ASSERT_TRUE(built(e));
  // door: a = (20,10), b = (20,0), looking from a to b is looking -y, so its
  // left is +x... the target walks -x to +x: from the right to the left.
  // It walks x = 18 -> 22 (crossing at step 20), then back (crossing at step 60).
  auto all = run(*e, 0, 100, [](int k) {
    const double x = k < 40 ? 18 + 0.1 * k : 22 - 0.1 * (k - 40);
    return Targets{at(3, x, 5, k < 40 ? 1 : -1, 0)};
  });
  auto raised = withState(all, AlarmState::Raised);
  ASSERT_EQ(raised.size(), 4u);
  // First crossing (+x, right to left of a->b = B_TO_A) confirmed 0.3 s later.
  EXPECT_EQ(raised[0].rule_id, "out");
  EXPECT_EQ(raised[1].rule_id, "any");
  EXPECT_EQ(raised[0].evidence.direction, "b_to_a");
  EXPECT_NEAR(seconds(raised[0].time_ns), 2.1 + 0.3, 1e-9);  // x = 20.1 at step 21
  EXPECT_EQ(raised[2].rule_id, "in");
  EXPECT_EQ(raised[3].rule_id, "any");
  EXPECT_EQ(raised[2].evidence.direction, "a_to_b");
  EXPECT_NEAR(seconds(raised[2].time_ns), 6.1 + 0.3, 1e-9);  // x = 19.9 at step 61
  // Momentary: each RAISED is CLEARED in the same step with the same id.
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(cleared.size(), 4u);
  EXPECT_EQ(cleared[0].alarm_id, raised[0].alarm_id);
  EXPECT_EQ(cleared[0].time_ns, raised[0].time_ns);
}

TEST(AlarmTripwire, DirectionIsLeftToRightOfAToB) {
  config::Site s = site(R"(rules { id: "w" kind: RULE_TRIPWIRE tripwire: "ns" direction: A_TO_B
                                    debounce_s: 0 })");
  auto* w = s.add_tripwires();  // a = (0,0) -> b = (0,1): left is x < 0
  w->set_id("ns");
  w->mutable_a()->set_x(0);
  w->mutable_a()->set_y(0);
  w->mutable_b()->set_x(0);
  w->mutable_b()->set_y(1);
  auto e = Engine::create(s);
  ASSERT_TRUE(built(e));
  auto all = run(*e, 0, 10, [](int k) { return Targets{at(1, -0.45 + 0.1 * k, 0.5, 1, 0)}; });
  ASSERT_EQ(withState(all, AlarmState::Raised).size(), 1u);
  EXPECT_EQ(all[0].evidence.direction, "a_to_b");
}

TEST(AlarmTripwire, PassingBesideTheSegmentOrTurningBackIsNoCrossing) {
  auto e = engine(R"(rules { id: "any" kind: RULE_TRIPWIRE tripwire: "door" debounce_s: 0.5
                              hysteresis: 0.2 })");
  ASSERT_TRUE(built(e));
  // Target 1 crosses the line x = 20 at y = 12, beyond the segment's end.
  // Target 2 steps 5 cm over the line and back within the debounce.
  // Target 3 wobbles 5 cm either side of the line (inside the band).
  auto all = run(*e, 0, 60, [](int k) {
    const double x2 = k == 20 || k == 21 ? 20.05 : 19.5;
    return Targets{at(1, 18 + 0.1 * k, 12), at(2, x2, 5), at(3, k % 2 ? 20.05 : 19.95, 3)};
  });
  for (const auto& a : all) ADD_FAILURE() << a.alarm_id << ": " << a.message;
}

TEST(AlarmLoitering, StayingTooLongRaisesWithDwell) {
  auto e = engine(R"(rules { id: "loiter" kind: RULE_LOITERING zone: "lobby" dwell_s: 10
                            debounce_s: 0.5 })");
  ASSERT_TRUE(built(e));
  // Enters at step 0 and stays 15 s, then leaves.
  auto all = run(*e, 0, 200, [](int k) { return Targets{at(4, k < 150 ? 5 : -5, 5)}; });
  auto raised = withState(all, AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 10.5, 1e-9);  // dwell + debounce
  EXPECT_NEAR(raised[0].evidence.value, 10.5, 1e-9);
  EXPECT_EQ(raised[0].evidence.threshold, 10);
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(cleared.size(), 1u);
  EXPECT_NEAR(seconds(cleared[0].time_ns), 15.0, 1e-9);
  // A stay shorter than dwell_s raises nothing.
  auto short_stay = engine(R"(rules { id: "loiter" kind: RULE_LOITERING zone: "lobby" dwell_s: 10 })");
  ASSERT_TRUE(built(short_stay));
  EXPECT_TRUE(run(*short_stay, 0, 200, [](int k) { return Targets{at(4, k < 95 ? 5 : -5, 5)}; }).empty());
}

TEST(AlarmSpeed, RunningRaisesAndSlowingBelowHysteresisClears) {
  auto e = engine(R"(rules { id: "run" kind: RULE_SPEED speed_mps: 2.5 hysteresis: 0.3
                            debounce_s: 0.5 cooldown_s: 0 })");
  ASSERT_TRUE(built(e));
  // 1.4 m/s, then 3.5 m/s from step 10, then 2.4 m/s (above 2.5 - 0.3) from
  // step 40, then 2.0 m/s from step 60.
  auto all = run(*e, 0, 80, [](int k) {
    const double v = k < 10 ? 1.4 : k < 40 ? 3.5 : k < 60 ? 2.4 : 2.0;
    return Targets{at(5, 50, 50, v * 0.6, v * 0.8)};
  });
  auto raised = withState(all, AlarmState::Raised);
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(raised.size(), 1u);
  ASSERT_EQ(cleared.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 1.5, 1e-9);
  EXPECT_NEAR(raised[0].evidence.value, 3.5, 1e-9);
  EXPECT_EQ(raised[0].evidence.threshold, 2.5);
  EXPECT_NEAR(seconds(cleared[0].time_ns), 6.0, 1e-9);
}

TEST(AlarmCrowding, ACrowdFormsAndDisperses) {
  auto e = engine(R"(rules { id: "crowd" kind: RULE_CROWDING zone: "lobby" max_count: 3
                            hysteresis: 0.4 debounce_s: 0.5 cooldown_s: 0 })");
  ASSERT_TRUE(built(e));
  // Targets 1..5 step into the lobby one per second (target n at n s), stay,
  // then leave one per second from 10 s.
  auto all = run(*e, 0, 160, [](int k) {
    Targets ts;
    for (std::uint64_t n = 1; n <= 5; ++n) {
      const bool in = k >= static_cast<int>(n) * 10 && k < 100 + static_cast<int>(n) * 10;
      ts.push_back(at(n, in ? 1.0 + static_cast<double>(n) : -5.0, 5));
    }
    return ts;
  });
  auto raised = withState(all, AlarmState::Raised);
  auto updated = withState(all, AlarmState::Updated);
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(raised.size(), 1u);
  ASSERT_EQ(cleared.size(), 1u);
  // 4 > 3 from 4 s, + debounce.
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 4.5, 1e-9);
  EXPECT_EQ(raised[0].target_ids.size(), 4u);
  EXPECT_EQ(raised[0].evidence.value, 4);
  EXPECT_EQ(raised[0].alarm_id, "crowd/lobby/" + std::to_string(kT0 + 45 * kStep));
  // Target 5 joins at 5 s: an update right away, with 5 ids.
  ASSERT_FALSE(updated.empty());
  EXPECT_NEAR(seconds(updated[0].time_ns), 5.0, 1e-9);
  EXPECT_EQ(updated[0].target_ids.size(), 5u);
  // Leaving from 11 s: ends at count <= 3 * (1 - 0.4) = 1.8, i.e. 1 left, at 14 s.
  EXPECT_NEAR(seconds(cleared[0].time_ns), 14.0, 1e-9);
}

TEST(AlarmTargetLost, DeletedOrVanishedInsideAZone) {
  auto e = engine(R"(rules { id: "lost" kind: RULE_TARGET_LOST zone: "lobby" debounce_s: 0.5 })",
                  EngineOptions{.absent_grace_s = 0.5});
  ASSERT_TRUE(built(e));
  // Target 1: inside, DELETED at step 20. Target 2: inside, absent from
  // step 20 on (gone 0.5 s later). Target 3: outside, deleted. Target 4:
  // inside for 0.3 s only (shorter than the debounce), deleted.
  auto all = run(*e, 0, 40, [](int k) {
    Targets ts;
    if (k <= 20) {
      Target t1 = at(1, 5, 5);
      if (k == 20) t1.state = TargetState::Deleted;
      ts.push_back(t1);
    }
    if (k < 20) ts.push_back(at(2, 6, 6));
    if (k <= 20) {
      Target t3 = at(3, 50, 5);
      if (k == 20) t3.state = TargetState::Deleted;
      ts.push_back(t3);
    }
    if (k >= 17 && k <= 20) {
      Target t4 = at(4, 3, 3);
      if (k == 20) t4.state = TargetState::Deleted;
      ts.push_back(t4);
    }
    return ts;
  });
  auto raised = withState(all, AlarmState::Raised);
  ASSERT_EQ(raised.size(), 2u);
  ASSERT_EQ(raised[0].target_ids.size(), 1u);
  EXPECT_EQ(raised[0].target_ids[0], 1u);
  EXPECT_NEAR(seconds(raised[0].time_ns), 2.0, 1e-9);
  ASSERT_EQ(raised[1].target_ids.size(), 1u);
  EXPECT_EQ(raised[1].target_ids[0], 2u);
  // Last seen at 1.9 s, gone once absent for more than 0.5 s: at 2.5 s.
  EXPECT_NEAR(seconds(raised[1].time_ns), 2.5, 1e-9);
  EXPECT_EQ(raised[1].rule_kind, "target_lost");
  EXPECT_EQ(withState(all, AlarmState::Cleared).size(), 2u);
}

TEST(AlarmCameraHealth, ACameraGoesSilentAndComesBack) {
  config::Site s = site(R"(rules { id: "health" kind: RULE_CAMERA_HEALTH timeout_s: 3 debounce_s: 0
                                    cooldown_s: 0 })");
  s.add_cameras()->set_id("cam1");
  s.add_cameras()->set_id("cam2");
  auto e = Engine::create(s);
  ASSERT_TRUE(built(e));
  std::vector<Alarm> all;
  for (int k = 0; k < 150; ++k) {
    const std::int64_t t = kT0 + k * kStep;
    StepContext ctx;
    ctx.cameras.push_back({"cam1", t});
    // cam2's status stops after 2 s and comes back at 10 s.
    if (k < 20 || k >= 100) ctx.cameras.push_back({"cam2", t});
    for (auto& a : e->step({}, t, ctx)) all.push_back(a);
  }
  auto raised = withState(all, AlarmState::Raised);
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(raised.size(), 1u);
  ASSERT_EQ(cleared.size(), 1u);
  ASSERT_EQ(raised[0].evidence.cameras.size(), 1u);
  EXPECT_EQ(raised[0].evidence.cameras[0], "cam2");
  // Last seen at 1.9 s; silent for timeout_s = 3 s at 4.9 s.
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 4.9, 1e-9);
  EXPECT_NEAR(seconds(cleared[0].time_ns), 10.0, 1e-9);
  EXPECT_EQ(raised[0].alarm_id, "health/cam2/" + std::to_string(kT0 + 49 * kStep));
  EXPECT_FALSE(withState(all, AlarmState::Updated).empty());
}

TEST(AlarmCameraHealth, CamerasTheSiteDoesNotNameAreNeitherWatchedNorKept) {
  // 500 invented camera ids, each reported once by a rogue status: none
  // raises a health alarm when it goes silent, none is remembered; the
  // site's own camera is still watched.
  config::Site s = site(R"(rules { id: "health" kind: RULE_CAMERA_HEALTH timeout_s: 1 debounce_s: 0 })");
  s.add_cameras()->set_id("cam1");
  auto e = Engine::create(s);
  ASSERT_TRUE(built(e));
  std::vector<Alarm> all;
  for (int k = 0; k < 40; ++k) {
    const std::int64_t t = kT0 + k * kStep;
    StepContext ctx;
    if (k < 10) ctx.cameras.push_back({"cam1", t});
    if (k == 0)
      for (int i = 0; i < 500; ++i) ctx.cameras.push_back({"fake" + std::to_string(i), t});
    for (auto& a : e->step({}, t, ctx)) all.push_back(a);
  }
  const auto raised = withState(all, AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_EQ(raised[0].evidence.cameras, std::vector<std::string>{"cam1"});
  EXPECT_EQ(e->foreignCameras(), 500u);
}

TEST(AlarmCameraHealth, TickReportsASilentCameraWithoutLosingTheTargets) {
  config::Site s = site(R"(
    rules { id: "health" kind: RULE_CAMERA_HEALTH camera: "cam1" timeout_s: 2 debounce_s: 0 }
    rules { id: "lost" kind: RULE_TARGET_LOST zone: "lobby" debounce_s: 0 }
    rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0 })");
  s.add_cameras()->set_id("cam1");
  auto e = Engine::create(s);
  ASSERT_TRUE(built(e));
  StepContext ctx;
  ctx.cameras.push_back({"cam1", kT0});
  ASSERT_EQ(e->step({at(1, 5, 5)}, kT0, ctx).size(), 1u);  // z raised
  // No Targets3D for 5 s (fusion silent): ticks once a second.
  std::vector<Alarm> all;
  for (int k = 1; k <= 5; ++k) {
    for (auto& a : e->tick(kT0 + k * kSecond, ctx)) all.push_back(a);
  }
  auto raised = withState(all, AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_EQ(raised[0].rule_id, "health");
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 2.0, 1e-9);
  EXPECT_TRUE(withState(all, AlarmState::Cleared).empty());  // target 1 neither lost nor left
  EXPECT_EQ(e->activeAlarms().size(), 2u);
}

TEST(AlarmSchedule, LocalTimeAndWindows) {
  // Sunday 2026-12-06 09:30 UTC.
  const std::int64_t t = std::int64_t{1'796'549'400} * kSecond;
  const LocalTime utc = localTime(t, 0);
  EXPECT_EQ(utc.weekday, 0);
  EXPECT_EQ(utc.minute_of_day, 9 * 60 + 30);
  const LocalTime tokyo = localTime(t, 9 * 3600);
  EXPECT_EQ(tokyo.minute_of_day, 18 * 60 + 30);
  const LocalTime la = localTime(t, -8 * 3600);  // 01:30 on Sunday
  EXPECT_EQ(la.weekday, 0);
  EXPECT_EQ(la.minute_of_day, 90);

  config::Rule rule;
  auto* night = rule.add_schedule();  // 22:00 - 06:00, starting Friday and Saturday
  night->set_start("22:00");
  night->set_end("06:00");
  night->add_weekdays(5);
  night->add_weekdays(6);
  std::string error;
  auto s = DailySchedule::parse(rule.schedule(), &error);
  ASSERT_TRUE(s) << error;
  EXPECT_TRUE(s->active({5, 23 * 60}));   // Friday 23:00
  EXPECT_TRUE(s->active({0, 5 * 60}));    // Sunday 05:00, the Saturday night
  EXPECT_FALSE(s->active({1, 5 * 60}));   // Monday 05:00, Sunday is not listed
  EXPECT_FALSE(s->active({5, 12 * 60}));  // Friday noon
  night->set_start("7:5");
  EXPECT_FALSE(DailySchedule::parse(rule.schedule(), &error));
  night->set_start("7:05");  // HH:MM is two digits each, as the site checks want
  EXPECT_FALSE(DailySchedule::parse(rule.schedule(), &error));
}

TEST(AlarmSchedule, ARuleRaisesOnlyInsideItsWindowAndClearsWhenItCloses) {
  // Active 09:00-10:00 local. The scripted time starts at kT0; choose the
  // offset so that local time is 09:59:58 at step 0.
  auto e = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0
                            schedule { start: "09:00" end: "10:00" } })");
  ASSERT_TRUE(built(e));
  const LocalTime base = localTime(kT0, 0);
  const int base_s = base.minute_of_day * 60 + static_cast<int>((kT0 / kSecond) % 60);
  StepContext ctx;
  ctx.utc_offset_s = (9 * 3600 + 59 * 60 + 58) - base_s;
  auto all = run(*e, 0, 40, [](int) { return Targets{at(1, 5, 5)}; }, ctx);
  ASSERT_EQ(withState(all, AlarmState::Raised).size(), 1u);
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(cleared.size(), 1u);
  EXPECT_NEAR(seconds(cleared[0].time_ns), 2.0, 1e-9);  // 10:00:00 local
  EXPECT_NE(cleared[0].message.find("outside schedule"), std::string::npos);
  // Outside the window a target standing in the zone raises nothing.
  auto later = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0
                                schedule { start: "09:00" end: "10:00" } })");
  ASSERT_TRUE(built(later));
  EXPECT_TRUE(run(*later, 30, 40, [](int) { return Targets{at(1, 5, 5)}; }, ctx).empty());
}

TEST(AlarmEngine, EvidencePathHoldsRecentPositions) {
  auto e = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 2 })",
                  EngineOptions{.path_spacing_s = 0.5, .path_length = 3});
  ASSERT_TRUE(built(e));
  auto raised = withState(run(*e, 0, 30, [](int k) { return Targets{at(1, 1 + 0.1 * k, 5)}; }),
                          AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  // Raised at step 20 (x = 3.0); positions every 0.5 s, the last 3: 2.0, 2.5, 3.0.
  ASSERT_EQ(raised[0].evidence.path.size(), 3u);
  EXPECT_NEAR(raised[0].evidence.path[0].x, 2.0, 1e-9);
  EXPECT_NEAR(raised[0].evidence.path[2].x, 3.0, 1e-9);
}

TEST(AlarmEngine, TentativeTargetsAreIgnoredAndADeletedTargetClearsItsAlarm) {
  auto e = engine(R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0 })");
  ASSERT_TRUE(built(e));
  auto all = run(*e, 0, 30, [](int k) {
    Target t = at(1, 5, 5);
    t.state = k < 10 ? TargetState::Tentative : k < 20 ? TargetState::Confirmed
                                                       : TargetState::Deleted;
    return k <= 20 ? Targets{t} : Targets{};
  });
  auto raised = withState(all, AlarmState::Raised);
  auto cleared = withState(all, AlarmState::Cleared);
  ASSERT_EQ(raised.size(), 1u);
  ASSERT_EQ(cleared.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].raised_time_ns), 1.0, 1e-9);  // first confirmed step
  EXPECT_NEAR(seconds(cleared[0].time_ns), 2.0, 1e-9);        // the DELETED step
  EXPECT_NE(cleared[0].message.find("target gone"), std::string::npos);
}

// --- fusion output (EngineOptions kTrackedInput): young, coasting and split targets ---

Target with(Target t, TargetState state, std::int64_t first_seen_ns = 0) {
  t.state = state;
  t.first_seen_ns = first_seen_ns;
  return t;
}

TEST(AlarmTracked, AYoungTargetRaisesOnlyOnceOldEnough) {
  const char* rules = R"(rules { id: "z" kind: RULE_ZONE_INTRUSION zone: "lobby" debounce_s: 0.5 })";
  // A target that appears in the zone at step 0: the debounce (0.5 s) is
  // over, but it raises at 1.5 s, when it is old enough.
  auto e = engine(rules, kTrackedInput);
  ASSERT_TRUE(built(e));
  auto raised = withState(run(*e, 0, 30, [](int) { return Targets{at(3, 5, 5)}; }), AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].time_ns), 1.5, 1e-9);
  // Fusion says it has existed for 2 s already: the debounce alone decides.
  auto old = engine(rules, kTrackedInput);
  ASSERT_TRUE(built(old));
  raised = withState(run(*old, 0, 30, [](int) { return Targets{with(at(3, 5, 5), TargetState::Confirmed, kT0 - 2 * kSecond)}; }),
                     AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].time_ns), 0.5, 1e-9);
  // A ghost that lives 1.2 s raises nothing; the default options raise it.
  auto ghost = [](int k) { return k < 12 ? Targets{at(4, 5, 5)} : Targets{}; };
  auto tracked = engine(rules, kTrackedInput);
  ASSERT_TRUE(built(tracked));
  EXPECT_TRUE(run(*tracked, 0, 30, ghost).empty());
  auto plain = engine(rules);
  ASSERT_TRUE(built(plain));
  EXPECT_EQ(withState(run(*plain, 0, 30, ghost), AlarmState::Raised).size(), 1u);
}

TEST(AlarmTracked, ACoastingTargetRaisesNothingUntilMeasuredAgain) {
  auto e = engine(R"(rules { id: "run" kind: RULE_SPEED speed_mps: 2.5 debounce_s: 0.5 })", kTrackedInput);
  ASSERT_TRUE(built(e));
  const std::int64_t born = kT0 - 10 * kSecond;
  // Measured at 3 m/s for 0.3 s, then coasting with that velocity (a
  // prediction) for 2 s: no alarm.
  auto coasting = [&](int k) {
    return Targets{with(at(5, 0.3 * k, 0, 3, 0), k < 3 ? TargetState::Confirmed : TargetState::Coasting, born)};
  };
  EXPECT_TRUE(run(*e, 0, 23, coasting).empty());
  // Measured running again: the condition has held all along, so it raises at once.
  auto raised = withState(run(*e, 23, 5, [&](int k) {
                            return Targets{with(at(5, 0.3 * k, 0, 3, 0), TargetState::Confirmed, born)};
                          }),
                          AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].time_ns), 2.3, 1e-9);
}

TEST(AlarmTracked, AYoungTargetsTripwireCrossingWaitsPendingInsteadOfBeingLost) {
  auto e = engine(R"(rules { id: "door" kind: RULE_TRIPWIRE tripwire: "door" debounce_s: 0.2 })", kTrackedInput);
  ASSERT_TRUE(built(e));
  // Appears at x = 19.5 at step 0 and crosses x = 20 at step 5 (0.5 s old):
  // the crossing is confirmed when it is 1.5 s old.
  auto raised = withState(run(*e, 0, 30, [](int k) { return Targets{at(8, 19.5 + 0.1 * k, 5, 1, 0)}; }),
                          AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  EXPECT_NEAR(seconds(raised[0].time_ns), 1.5, 1e-9);
  EXPECT_EQ(raised[0].evidence.direction, "b_to_a");  // +x across the door (AlarmTripwire above)
}

TEST(AlarmTracked, ASplitTargetRaisesOnceButTwoPeopleWhoCameApartRaiseTwice) {
  const char* rules = R"(rules { id: "loiter" kind: RULE_LOITERING zone: "lobby" dwell_s: 2 debounce_s: 0 })";
  const std::int64_t born = kT0 - 10 * kSecond;
  // Target 1 loiters from step 0 (raised at 2 s). At 1 s fusion splits it: a
  // second id, 0.2 m away, that stays beside it: no second alarm.
  auto e = engine(rules, kTrackedInput);
  ASSERT_TRUE(built(e));
  auto split = [&](int k) {
    Targets ts{with(at(1, 5, 5), TargetState::Confirmed, born)};
    if (k >= 10) ts.push_back(with(at(2, 5.2, 5), TargetState::Confirmed, kT0 + k * kStep - 2 * kSecond));
    return ts;
  };
  auto raised = withState(run(*e, 0, 60, split), AlarmState::Raised);
  ASSERT_EQ(raised.size(), 1u);
  ASSERT_EQ(raised[0].target_ids.size(), 1u);
  EXPECT_EQ(raised[0].target_ids[0], 1u);
  // Two people who were first seen 3 m apart and now stand 0.3 m apart in the zone: one alarm each.
  auto pair = engine(rules, kTrackedInput);
  ASSERT_TRUE(built(pair));
  auto apart = [&](int k) {
    const double close = k < 5 ? 3.0 : 0.3;
    return Targets{with(at(1, 5, 5), TargetState::Confirmed, born),
                   with(at(2, 5 + close, 5), TargetState::Confirmed, born)};
  };
  EXPECT_EQ(withState(run(*pair, 0, 60, apart), AlarmState::Raised).size(), 2u);
}

TEST(AlarmGeometry, PolygonAndSegment) {
  const Polygon tri({{0, 0}, {4, 0}, {0, 4}});
  EXPECT_TRUE(tri.contains({1, 1}));
  EXPECT_FALSE(tri.contains({3, 3}));
  EXPECT_NEAR(tri.distanceToEdge({3, 3}), std::sqrt(2.0), 1e-12);
  const Segment s{{0, 0}, {0, 2}};
  EXPECT_GT(s.signedDistance({-1, 1}), 0);  // left of a->b
  EXPECT_NEAR(s.signedDistance({3, 1}), -3, 1e-12);
  EXPECT_TRUE(s.intersects({-1, 1}, {1, 1}));
  EXPECT_FALSE(s.intersects({-1, 3}, {1, 3}));
}

}  // namespace
}  // namespace panoptes::alarm
