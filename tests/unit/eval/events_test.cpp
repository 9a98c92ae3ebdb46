// eval::matchEvents on the standard scenario's expected events: alarms made
// from the events themselves, then moved, repeated or dropped.
#include <cmath>

#include <gtest/gtest.h>

#include "panoptes/eval/events.hpp"
#include "standard_world.hpp"

namespace panoptes::eval {
namespace {

ReportedAlarm answerTo(const ExpectedAlarm& e, double delay_s, std::uint32_t walker = 0) {
  ReportedAlarm a;
  a.time_s = e.time_s + delay_s;
  a.rule_id = e.rule_id;
  a.kind = e.kind;
  a.walker_id = walker;
  a.camera = e.camera;
  a.direction = e.direction;
  a.x = e.x;
  a.y = e.y;
  a.alarm_id = e.rule_id + "/" + std::to_string(e.time_s);
  return a;
}

TEST(EvalEvents, EveryEventAnsweredInTimeIsMatched) {
  const auto events = expectedAlarms(world(), false);
  ASSERT_GE(events.size(), 5u);
  std::vector<ReportedAlarm> alarms;
  for (const auto& e : events) alarms.push_back(answerTo(e, 0.5));
  const EventReport r = matchEvents(events, alarms, &world());
  EXPECT_EQ(r.matched, static_cast<int>(events.size()));
  EXPECT_EQ(r.missed, 0);
  EXPECT_TRUE(r.duplicates.empty());
  EXPECT_TRUE(r.false_alarms.empty());
  for (const auto& x : r.expected) EXPECT_NEAR(x.delay_s, 0.5, 1e-9);
}

TEST(EvalEvents, LateWrongRuleAndRepeatedAlarms) {
  // Three events of different rules or kinds, so that no alarm of one can answer another.
  std::vector<ExpectedAlarm> three;
  for (const auto& e : expectedAlarms(world(), false)) {
    bool other = true;
    for (const auto& t : three) other = other && (t.rule_id != e.rule_id || t.kind != e.kind);
    if (other && three.size() < 3) three.push_back(e);
  }
  ASSERT_EQ(three.size(), 3u);
  const auto& events = three;
  std::vector<ReportedAlarm> alarms;
  alarms.push_back(answerTo(events[2], 3.5));  // too late: a miss, and a false alarm
  alarms.push_back(answerTo(events[0], 0.2));
  ReportedAlarm again = answerTo(events[0], 1.5);  // the same walker's event again: a duplicate
  for (const auto& w : world().walkers(static_cast<int>(std::lround(again.time_s * world().fps()))))
    if (w.id == events[0].walker_id) again.x = w.position.x, again.y = w.position.y;  // where it is by then
  alarms.push_back(again);
  ReportedAlarm other = answerTo(events[1], 0.2);
  other.rule_id = "no_such_rule";  // answers nothing
  alarms.push_back(other);
  const EventReport r = matchEvents(three, alarms, &world());
  EXPECT_EQ(r.matched, 1);
  EXPECT_EQ(r.missed, 2);
  EXPECT_EQ(r.duplicates, std::vector<int>{2});
  EXPECT_EQ(r.false_alarms, (std::vector<int>{0, 3}));
}

TEST(EvalEvents, AWalkerIdChoosesAmongCandidatesAndTheWindowCounts) {
  const auto events = expectedAlarms(world(), true);
  const ExpectedAlarm& e = events.front();
  std::vector<ReportedAlarm> alarms = {answerTo(e, 0.1, e.walker_id + 1), answerTo(e, 0.7, e.walker_id)};
  const EventReport r = matchEvents({e}, alarms, &world());
  ASSERT_EQ(r.expected.size(), 1u);
  EXPECT_EQ(r.expected[0].alarm, 1);  // the other walker's alarm does not answer it
  EXPECT_EQ(r.false_alarms, std::vector<int>{0});
  // An event too close to the end of the run is not counted, and takes its alarm.
  EventOptions o;
  o.until_s = e.time_s + 1.0;
  const EventReport cut = matchEvents({e}, alarms, &world(), o);
  EXPECT_TRUE(cut.expected.empty());
  EXPECT_EQ(cut.false_alarms, std::vector<int>{});  // alarms after until_s - late_s are not judged
}

TEST(EvalEvents, KindOfAnAlarm) {
  EXPECT_EQ(eventKindOf("zone_intrusion", msg::RAISED), "zone_enter");
  EXPECT_EQ(eventKindOf("zone_intrusion", msg::CLEARED), "zone_exit");
  EXPECT_EQ(eventKindOf("zone_intrusion", msg::UPDATED), "");
  EXPECT_EQ(eventKindOf("speed", msg::RAISED), "running");
  EXPECT_EQ(eventKindOf("tripwire", msg::CLEARED), "");
  EXPECT_EQ(eventKindOf("camera_health", msg::RAISED), "camera_health");
}

}  // namespace
}  // namespace panoptes::eval
