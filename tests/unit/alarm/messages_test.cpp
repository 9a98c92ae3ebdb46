// The alarm node's conversions between bus messages and the core's types.
#include <gtest/gtest.h>

#include "node/messages.hpp"

namespace panoptes::alarm_node {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

TEST(AlarmMessages, TargetsFromATargets3DMessage) {
  msg::Targets3D m;
  m.set_time_ns(5 * kSecond);
  auto* t = m.add_targets();
  t->set_global_id(42);
  t->mutable_position()->set_x(1.5);
  t->mutable_velocity()->set_y(-2);
  t->add_cameras("cam3");
  t->set_state(msg::TARGET_COASTING);
  t->set_first_seen_ns(4 * kSecond);
  m.add_targets()->set_state(msg::TARGET_DELETED);
  m.add_targets()->set_state(msg::TARGET_TENTATIVE);
  m.add_targets()->set_state(msg::TARGET_CONFIRMED);
  const alarm::Targets ts = targetsFrom(m);
  ASSERT_EQ(ts.size(), 4u);
  EXPECT_EQ(ts[0].id, 42u);
  EXPECT_EQ(ts[0].position.x, 1.5);
  EXPECT_EQ(ts[0].velocity.y, -2);
  EXPECT_EQ(ts[0].cameras, std::vector<std::string>{"cam3"});
  EXPECT_EQ(ts[0].state, alarm::TargetState::Coasting);
  EXPECT_EQ(ts[0].first_seen_ns, 4 * kSecond);
  EXPECT_EQ(ts[1].state, alarm::TargetState::Deleted);
  EXPECT_EQ(ts[2].state, alarm::TargetState::Tentative);
  EXPECT_EQ(ts[3].state, alarm::TargetState::Confirmed);
}

TEST(AlarmMessages, EveryFieldOfAnAlarmGoesIntoItsMessage) {
  alarm::Alarm a;
  a.alarm_id = "loiter/t7/100";
  a.rule_id = "loiter";
  a.rule_kind = "loitering";
  a.state = alarm::AlarmState::Updated;
  a.severity = alarm::Severity::Critical;
  a.target_ids = {7, 9};
  a.where = alarm::Vec3{1, 2, 3};
  a.zone_id = "lobby";
  a.raised_time_ns = 100;
  a.time_ns = 200;
  a.message = "target 7 loitering";
  a.evidence.cameras = {"cam1", "cam2"};
  a.evidence.value = 12.5;
  a.evidence.threshold = 10;
  a.evidence.direction = "a_to_b";
  a.evidence.path = {{1, 1, 0}, {2, 2, 0.5}};
  a.update_count = 3;
  const msg::Alarm m = toMessage(a);
  EXPECT_EQ(m.alarm_id(), "loiter/t7/100");
  EXPECT_EQ(m.rule_id(), "loiter");
  EXPECT_EQ(m.rule_kind(), "loitering");
  EXPECT_EQ(m.state(), msg::UPDATED);
  EXPECT_EQ(m.severity(), msg::CRITICAL);
  ASSERT_EQ(m.target_ids_size(), 2);
  EXPECT_EQ(m.target_ids(1), 9u);
  ASSERT_TRUE(m.has_where());
  EXPECT_EQ(m.where().z(), 3);
  EXPECT_EQ(m.zone_id(), "lobby");
  EXPECT_EQ(m.raised_time_ns(), 100);
  EXPECT_EQ(m.time_ns(), 200);
  EXPECT_EQ(m.message(), "target 7 loitering");
  ASSERT_EQ(m.evidence().cameras_size(), 2);
  EXPECT_EQ(m.evidence().cameras(1), "cam2");
  EXPECT_EQ(m.evidence().value(), 12.5);
  EXPECT_EQ(m.evidence().threshold(), 10);
  EXPECT_EQ(m.evidence().direction(), "a_to_b");
  ASSERT_EQ(m.evidence().path_size(), 2);
  EXPECT_EQ(m.evidence().path(1).y(), 2);
  EXPECT_EQ(m.evidence().path(1).z(), 0.5);
  EXPECT_EQ(m.update_count(), 3u);
  EXPECT_TRUE(m.evidence().snapshot_jpeg().empty());  // the output thread's

  // And back (the state file, for Engine::restore): every field again.
  const alarm::Alarm b = fromMessage(m);
  EXPECT_EQ(toMessage(b).SerializeAsString(), m.SerializeAsString());
  EXPECT_EQ(b.state, alarm::AlarmState::Updated);
  EXPECT_EQ(b.severity, alarm::Severity::Critical);
  ASSERT_TRUE(b.where);
  EXPECT_EQ(b.where->z, 3);
  EXPECT_EQ(b.evidence.path.size(), 2u);
  EXPECT_EQ(b.update_count, 3u);
  msg::Alarm no_place = m;
  no_place.clear_where();
  EXPECT_FALSE(fromMessage(no_place).where);
}

TEST(AlarmMessages, StatesAndSeveritiesAndAnAlarmWithoutAPlace) {
  alarm::Alarm a;  // camera health: no target, no `where`
  a.state = alarm::AlarmState::Cleared;
  a.severity = alarm::Severity::Info;
  EXPECT_FALSE(toMessage(a).has_where());
  EXPECT_TRUE(toMessage(a).has_evidence());
  EXPECT_EQ(toMessage(a).state(), msg::CLEARED);
  EXPECT_EQ(toMessage(a).severity(), msg::INFO);
  a.state = alarm::AlarmState::Raised;
  a.severity = alarm::Severity::Warning;
  const auto all = toMessages({a, a});
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[1].state(), msg::RAISED);
  EXPECT_EQ(all[1].severity(), msg::WARNING);
}

}  // namespace
}  // namespace panoptes::alarm_node
