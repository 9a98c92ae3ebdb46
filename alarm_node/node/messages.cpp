#include "node/messages.hpp"

namespace panoptes::alarm_node {
namespace {

alarm::TargetState stateFrom(msg::TargetState s) {
  switch (s) {
    case msg::TARGET_TENTATIVE: return alarm::TargetState::Tentative;
    case msg::TARGET_COASTING: return alarm::TargetState::Coasting;
    case msg::TARGET_DELETED: return alarm::TargetState::Deleted;
    default: return alarm::TargetState::Confirmed;
  }
}

msg::AlarmState stateOf(alarm::AlarmState s) {
  switch (s) {
    case alarm::AlarmState::Raised: return msg::RAISED;
    case alarm::AlarmState::Updated: return msg::UPDATED;
    case alarm::AlarmState::Cleared: return msg::CLEARED;
  }
  return msg::ALARM_STATE_UNSPECIFIED;
}

msg::Severity severityOf(alarm::Severity s) {
  switch (s) {
    case alarm::Severity::Info: return msg::INFO;
    case alarm::Severity::Warning: return msg::WARNING;
    case alarm::Severity::Critical: return msg::CRITICAL;
  }
  return msg::SEVERITY_UNSPECIFIED;
}

alarm::AlarmState stateFrom(msg::AlarmState s) {
  switch (s) {
    case msg::UPDATED: return alarm::AlarmState::Updated;
    case msg::CLEARED: return alarm::AlarmState::Cleared;
    default: return alarm::AlarmState::Raised;
  }
}

alarm::Severity severityFrom(msg::Severity s) {
  switch (s) {
    case msg::INFO: return alarm::Severity::Info;
    case msg::CRITICAL: return alarm::Severity::Critical;
    default: return alarm::Severity::Warning;
  }
}

alarm::Vec3 pointOf(const msg::Point3& p) { return {p.x(), p.y(), p.z()}; }

void setPoint(msg::Point3& to, const alarm::Vec3& p) {
  to.set_x(p.x);
  to.set_y(p.y);
  to.set_z(p.z);
}

}  // namespace

alarm::Targets targetsFrom(const msg::Targets3D& message) {
  alarm::Targets out;
  out.reserve(static_cast<std::size_t>(message.targets_size()));
  for (const msg::Target3D& m : message.targets()) {
    alarm::Target t;
    t.id = m.global_id();
    t.position = {m.position().x(), m.position().y(), m.position().z()};
    t.velocity = {m.velocity().x(), m.velocity().y(), m.velocity().z()};
    t.cameras.assign(m.cameras().begin(), m.cameras().end());
    t.first_seen_ns = m.first_seen_ns();
    t.state = stateFrom(m.state());
    out.push_back(std::move(t));
  }
  return out;
}

msg::Alarm toMessage(const alarm::Alarm& a) {
  msg::Alarm m;
  m.set_alarm_id(a.alarm_id);
  m.set_rule_id(a.rule_id);
  m.set_rule_kind(a.rule_kind);
  m.set_state(stateOf(a.state));
  m.set_severity(severityOf(a.severity));
  for (const std::uint64_t id : a.target_ids) m.add_target_ids(id);
  if (a.where) setPoint(*m.mutable_where(), *a.where);
  m.set_zone_id(a.zone_id);
  m.set_raised_time_ns(a.raised_time_ns);
  m.set_time_ns(a.time_ns);
  m.set_message(a.message);
  msg::Evidence& e = *m.mutable_evidence();
  for (const std::string& cam : a.evidence.cameras) e.add_cameras(cam);
  e.set_value(a.evidence.value);
  e.set_threshold(a.evidence.threshold);
  e.set_direction(a.evidence.direction);
  for (const alarm::Vec3& p : a.evidence.path) setPoint(*e.add_path(), p);
  m.set_update_count(a.update_count);
  return m;
}

alarm::Alarm fromMessage(const msg::Alarm& m) {
  alarm::Alarm a;
  a.alarm_id = m.alarm_id();
  a.rule_id = m.rule_id();
  a.rule_kind = m.rule_kind();
  a.state = stateFrom(m.state());
  a.severity = severityFrom(m.severity());
  a.target_ids.assign(m.target_ids().begin(), m.target_ids().end());
  if (m.has_where()) a.where = pointOf(m.where());
  a.zone_id = m.zone_id();
  a.raised_time_ns = m.raised_time_ns();
  a.time_ns = m.time_ns();
  a.message = m.message();
  const msg::Evidence& e = m.evidence();
  a.evidence.cameras.assign(e.cameras().begin(), e.cameras().end());
  a.evidence.value = e.value();
  a.evidence.threshold = e.threshold();
  a.evidence.direction = e.direction();
  for (const msg::Point3& p : e.path()) a.evidence.path.push_back(pointOf(p));
  a.update_count = m.update_count();
  return a;
}

std::vector<msg::Alarm> toMessages(const std::vector<alarm::Alarm>& alarms) {
  std::vector<msg::Alarm> out;
  out.reserve(alarms.size());
  for (const alarm::Alarm& a : alarms) out.push_back(toMessage(a));
  return out;
}

}  // namespace panoptes::alarm_node
