#include "lifecycle.hpp"

namespace panoptes::alarm {

Alarm& Lifecycle::start(Cause& c, const CauseKey& key, Nanos t) const {
  c.alarm = std::make_unique<Alarm>();
  Alarm& a = *c.alarm;
  a.alarm_id = rule_.id + "/" + key.str() + "/" + std::to_string(t);
  a.rule_id = rule_.id;
  a.rule_kind = rule_.kind_name;
  a.state = AlarmState::Raised;
  a.severity = rule_.severity;
  a.zone_id = rule_.place_id;
  a.raised_time_ns = t;
  a.time_ns = t;
  c.last_update_ns = t;
  return a;
}

Alarm Lifecycle::clear(Cause& c, Nanos t, const char* reason) const {
  Alarm a = std::move(*c.alarm);
  c.alarm.reset();
  a.state = AlarmState::Cleared;
  a.time_ns = t;
  if (*reason) a.message = std::string("ended (") + reason + "): " + a.message;
  c.cooldown_until = t + rule_.cooldown;
  return a;
}

}  // namespace panoptes::alarm
