#include "panoptes/alarm/engine.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "panoptes/alarm/geometry.hpp"
#include "panoptes/alarm/schedule.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/time.hpp"
#include "slots.hpp"

namespace panoptes::alarm {
namespace {


std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

// Segment::signedDistance with the normal computed once.
struct Line {
  Vec2 a;
  Vec2 normal;  // unit, pointing to the left of a->b
  Line() = default;
  explicit Line(const Segment& s) : a(s.a) {
    const double len = s.length();
    normal = len > 0 ? Vec2{-(s.b.y - s.a.y) / len, (s.b.x - s.a.x) / len} : Vec2{};
  }
  double signedDistance(Vec2 p) const { return (p.x - a.x) * normal.x + (p.y - a.y) * normal.y; }
};

// One possible alarm (a rule and a target, zone or camera) and its lifecycle.
struct Cause {
  bool condition = false;        // the rule's condition held at the last step
  Nanos condition_since = 0;     // since when, without a break
  Nanos cooldown_until = kNever; // no RAISED before this
  Nanos last_update_ns = 0;
  std::unique_ptr<Alarm> alarm;  // the active alarm, if any
  bool idle() const { return !condition && !alarm; }
};

// Zone membership with hysteresis: in when inside the polygon, out when
// more than `hysteresis` metres outside it.
struct Membership {
  bool inside = false;
  Nanos since = 0;
};

// A rule's state for one target.
struct TargetRuleState {
  Cause cause;
  Membership zone;
  int last_side = 0;        // tripwire: confirmed side, +1 left of a->b, -1 right, 0 unknown
  int pending_side = 0;     // tripwire: side of a crossing awaiting debounce
  Nanos pending_since = 0;
};

// What a cause is, for alarm ids and messages.
struct CauseKey {
  std::uint64_t target_id = 0;
  const std::string* name = nullptr;  // zone or camera id; null: a target
  std::string str() const { return name ? *name : "t" + std::to_string(target_id); }
};

struct RuleRuntime {
  config::Rule config;
  std::string id;
  std::string kind_name;
  Severity severity = Severity::Warning;
  int zone = -1;                 // index into Impl::zones
  std::string place_id;          // zone or tripwire id
  Segment tripwire;
  Line tripwire_line;            // the same, with its normal precomputed
  DailySchedule schedule;
  Nanos debounce = 0;
  Nanos cooldown = 0;
  Nanos dwell = 0;
  Nanos timeout = 0;
  double hysteresis = 0;
  bool open = true;              // inside its schedule at the last step
  std::vector<TargetRuleState> targets;    // by slot
  Cause crowd;                              // crowding
  std::map<std::string, Cause> cameras;     // camera health, by camera id
};

// One of the three severities checkAlarmRules allows.
Severity severityOf(const std::string& s) {
  if (s == "info") return Severity::Info;
  if (s == "critical") return Severity::Critical;
  return Severity::Warning;
}

// Every problem checkAlarmRules found, in one Error: the first one's field,
// and each problem with its field in the message.
Error siteError(const config::Diagnostics& problems) {
  const auto& all = problems.items();
  std::string message = all.front().message;
  for (std::size_t i = 1; i < all.size(); ++i) message += "; " + all[i].field + ": " + all[i].message;
  return Error{all.front().field, message};
}

bool needsZone(config::RuleKind k) {
  return k == config::RULE_ZONE_INTRUSION || k == config::RULE_LOITERING ||
         k == config::RULE_CROWDING || k == config::RULE_TARGET_LOST;
}

const char* directionName(int to_side) { return to_side < 0 ? "a_to_b" : "b_to_a"; }

// "zone_intrusion", "tripwire", ... (the Alarm.rule_kind strings).
std::string ruleKindName(config::RuleKind kind) {
  switch (kind) {
    case config::RULE_ZONE_INTRUSION: return "zone_intrusion";
    case config::RULE_TRIPWIRE: return "tripwire";
    case config::RULE_LOITERING: return "loitering";
    case config::RULE_SPEED: return "speed";
    case config::RULE_CROWDING: return "crowding";
    case config::RULE_TARGET_LOST: return "target_lost";
    case config::RULE_CAMERA_HEALTH: return "camera_health";
  }
  return "unknown";
}

}  // namespace

struct Engine::Impl {
  EngineOptions options;
  std::vector<Polygon> zones;
  std::vector<std::string> site_cameras;
  std::vector<RuleRuntime> rules;
  SlotTable slots;
  std::map<std::string, Nanos> camera_last_seen;
  Nanos first_step_ns = kNever;

  explicit Impl(const EngineOptions& o) : options(o), slots(o) {}
  std::vector<Alarm>* out = nullptr;
  static constexpr std::size_t kNoSlot = static_cast<std::size_t>(-1);
  std::size_t current_slot = kNoSlot;  // the target whose rule state advance() works on

  // May the target at slot i raise an alarm of rule r now (EngineOptions)?
  bool targetMayRaise(const RuleRuntime& r, std::size_t i, Nanos t) const {
    const Slot& s = slots[i];
    if (!s.measured || t - s.first_seen < fromSeconds(options.min_target_age_s)) return false;
    const double radius = options.duplicate_radius_m;
    const auto kind = r.config.kind();
    if (radius <= 0 || !(kind == config::RULE_ZONE_INTRUSION || kind == config::RULE_LOITERING ||
                         kind == config::RULE_SPEED)) {
      return true;
    }
    if (!s.born_near) return true;
    for (std::size_t k = 0; k < slots.size(); ++k) {
      if (k == i || !slots[k].used || !r.targets[k].cause.alarm) continue;
      if (std::hypot(slots[k].pos.x - s.pos.x, slots[k].pos.y - s.pos.y) <= radius) return false;
    }
    return true;
  }

  // --- lifecycle -----------------------------------------------------------

  template <class Fill>
  void raise(RuleRuntime& r, Cause& c, const CauseKey& key, Nanos t, Fill&& fill) {
    auto a = std::make_unique<Alarm>();
    a->alarm_id = r.id + "/" + key.str() + "/" + std::to_string(t);
    a->rule_id = r.id;
    a->rule_kind = r.kind_name;
    a->state = AlarmState::Raised;
    a->severity = r.severity;
    a->zone_id = r.place_id;
    a->raised_time_ns = t;
    a->time_ns = t;
    fill(*a);
    out->push_back(*a);
    c.alarm = std::move(a);
    c.last_update_ns = t;
  }

  // `reason` empty: a momentary alarm, its message stays as it was.
  void clear(const RuleRuntime& r, Cause& c, Nanos t, const char* reason) {
    Alarm& a = *c.alarm;
    a.state = AlarmState::Cleared;
    a.time_ns = t;
    if (*reason) a.message = std::string("ended (") + reason + "): " + a.message;
    out->push_back(a);
    c.alarm.reset();
    c.cooldown_until = t + r.cooldown;
  }

  // One step of a lasting condition: debounce, cooldown, schedule, updates.
  template <class Fill>
  void advance(RuleRuntime& r, Cause& c, const CauseKey& key, bool condition,
               bool evidence_changed, Nanos t, const char* end_reason, Fill&& fill) {
    if (!condition) {
      c.condition = false;
      if (c.alarm) clear(r, c, t, end_reason);
      return;
    }
    if (!c.condition) {
      c.condition = true;
      c.condition_since = t;
    }
    if (!c.alarm) {
      if (r.open && t - c.condition_since >= r.debounce && t >= c.cooldown_until &&
          (current_slot == kNoSlot || targetMayRaise(r, current_slot, t))) {
        raise(r, c, key, t, fill);
      }
      return;
    }
    if (evidence_changed || t - c.last_update_ns >= fromSeconds(options.update_period_s)) {
      Alarm& a = *c.alarm;
      a.state = AlarmState::Updated;
      a.time_ns = t;
      ++a.update_count;
      fill(a);
      out->push_back(a);
      c.last_update_ns = t;
    }
  }

  // A momentary event (tripwire crossing, target lost): RAISED and CLEARED.
  template <class Fill>
  void fire(RuleRuntime& r, Cause& c, const CauseKey& key, Nanos t, Fill&& fill) {
    if (!r.open || t < c.cooldown_until) return;
    raise(r, c, key, t, fill);
    clear(r, c, t, "");
  }

  // --- evidence --------------------------------------------------------------

  void fillTarget(Alarm& a, const Slot& s) const {
    a.target_ids.assign(1, s.id);
    a.where = s.position;
    a.evidence.cameras = s.cameras;
    a.evidence.path.clear();
    if (a.state == AlarmState::Updated && !options.path_in_updates) return;
    a.evidence.path.assign(s.path.begin(), s.path.end());
  }

  // --- rules -----------------------------------------------------------------

  bool updateMembership(const RuleRuntime& r, Membership& m, Vec2 p, Nanos t) const {
    const Polygon& zone = zones[static_cast<std::size_t>(r.zone)];
    if (!m.inside) {
      if (zone.contains(p)) m = {true, t};
    } else if (!zone.nearBox(p, r.hysteresis) ||
               (!zone.contains(p) && zone.distanceToEdge(p) > r.hysteresis)) {
      m.inside = false;
    }
    return m.inside;
  }

  void zoneIntrusion(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const bool in = updateMembership(r, st.zone, s.pos, t);
    if (!in && st.cause.idle()) return;
    advance(r, st.cause, {s.id, nullptr}, in, false, t, "left the zone", [&](Alarm& a) {
      fillTarget(a, s);
      a.message = "target " + std::to_string(s.id) + " in zone '" + r.place_id + "'";
    });
  }

  void loitering(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const bool in = updateMembership(r, st.zone, s.pos, t);
    const bool cond = in && t - st.zone.since >= r.dwell;
    if (!cond && st.cause.idle()) return;
    advance(r, st.cause, {s.id, nullptr}, cond, false, t, "left the zone", [&](Alarm& a) {
      fillTarget(a, s);
      const double dwell = toSeconds(t - st.zone.since);
      a.evidence.value = dwell;
      a.evidence.threshold = r.config.dwell_s();
      a.message = "target " + std::to_string(s.id) + " loitering in zone '" + r.place_id + "' for " +
                  number(dwell) + " s (limit " + number(r.config.dwell_s()) + " s)";
    });
  }

  void speed(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const double v2 = s.velocity.x * s.velocity.x + s.velocity.y * s.velocity.y;
    const double limit = r.config.speed_mps();
    const double low = std::max(0.0, limit - r.hysteresis);
    const bool cond = st.cause.condition ? v2 >= low * low : v2 > limit * limit;
    if (!cond && st.cause.idle()) return;
    const double v = std::sqrt(v2);
    advance(r, st.cause, {s.id, nullptr}, cond, false, t, "slowed down", [&](Alarm& a) {
      fillTarget(a, s);
      a.evidence.value = v;
      a.evidence.threshold = limit;
      a.message = "target " + std::to_string(s.id) + " moving at " + number(v) + " m/s (limit " + number(limit) +
                  " m/s)";
    });
  }

  // The side a target is on is "confirmed" once it is beyond the band of
  // +-hysteresis/2 around the line (or at first sight). A crossing of the
  // segment away from the confirmed side is pending until, debounce_s
  // later, the target is beyond the band on the new side; coming back
  // beyond the band on the old side cancels it.
  void tripwire(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const double d = r.tripwire_line.signedDistance(s.pos);
    const int side = (d > 0) - (d < 0);
    const double half_band = r.hysteresis / 2;
    const int banded = d > half_band ? 1 : d < -half_band ? -1 : 0;
    if (st.pending_side != 0) {
      if (banded == -st.pending_side) {
        st.pending_side = 0;  // went back before the crossing was confirmed
      } else if (banded == st.pending_side && t - st.pending_since >= r.debounce &&
                 targetMayRaise(r, i, t)) {
        const int to = st.pending_side;
        st.pending_side = 0;
        st.last_side = to;
        fire(r, st.cause, {s.id, nullptr}, t, [&](Alarm& a) {
          fillTarget(a, s);
          a.evidence.direction = directionName(to);
          a.evidence.value = std::hypot(s.velocity.x, s.velocity.y);
          a.message = "target " + std::to_string(s.id) + " crossed tripwire '" + r.place_id + "' " +
                      directionName(to);
        });
      }
      return;
    }
    if (st.last_side == 0) {
      st.last_side = side;  // first sight (0 only exactly on the line)
      return;
    }
    if (side == -st.last_side && s.has_prev && r.tripwire.intersects(s.prev_pos, s.pos)) {
      const config::Direction dir = side < 0 ? config::A_TO_B : config::B_TO_A;
      if (r.config.direction() == config::DIRECTION_ANY || r.config.direction() == dir) {
        st.pending_side = side;
        st.pending_since = t;
      } else if (banded == side) {
        st.last_side = side;  // crossed the other way: no alarm for this rule
      }
    } else if (banded == -st.last_side) {
      st.last_side = banded;  // went round the segment's end
    }
  }

  void crowding(RuleRuntime& r, Nanos t) {
    for (const std::size_t i : slots.present()) updateMembership(r, r.targets[i].zone, slots[i].pos, t);
    std::vector<std::size_t> inside;
    for (std::size_t i = 0; i < slots.size(); ++i) {
      if (slots[i].used && !slots[i].gone && r.targets[i].zone.inside) inside.push_back(i);
    }
    const double count = static_cast<double>(inside.size());
    const double limit = r.config.max_count();
    const bool cond =
        r.crowd.condition ? count > limit * (1.0 - r.hysteresis) : count > limit;
    if (!cond && r.crowd.idle()) return;
    std::vector<std::uint64_t> ids;
    for (const std::size_t i : inside) ids.push_back(slots[i].id);
    std::sort(ids.begin(), ids.end());
    const bool changed = r.crowd.alarm && ids != r.crowd.alarm->target_ids;
    advance(r, r.crowd, {0, &r.place_id}, cond, changed, t, "the crowd dispersed",
            [&](Alarm& a) {
              a.target_ids = ids;
              Vec3 mean;
              std::set<std::string> cams;
              for (const std::size_t i : inside) {
                mean.x += slots[i].position.x / count;
                mean.y += slots[i].position.y / count;
                mean.z += slots[i].position.z / count;
                cams.insert(slots[i].cameras.begin(), slots[i].cameras.end());
              }
              a.where = mean;
              a.evidence.cameras.assign(cams.begin(), cams.end());
              a.evidence.value = count;
              a.evidence.threshold = limit;
              a.message = std::to_string(ids.size()) + " targets in zone '" + r.place_id + "' (limit " +
                          std::to_string(r.config.max_count()) + ")";
            });
  }

  void cameraHealth(RuleRuntime& r, Nanos t) {
    auto check = [&](const std::string& cam) {
      const auto seen = camera_last_seen.find(cam);
      const Nanos last = seen != camera_last_seen.end() ? seen->second : first_step_ns;
      const Nanos silence = t - last;
      const bool cond = silence >= r.timeout;
      Cause& c = r.cameras[cam];
      advance(r, c, {0, &cam}, cond, false, t, "camera seen again", [&](Alarm& a) {
        a.evidence.cameras.assign(1, cam);
        a.evidence.value = toSeconds(silence);
        a.evidence.threshold = r.config.timeout_s();
        a.message = "camera " + cam + " silent for " + number(toSeconds(silence)) + " s (limit " +
                    number(r.config.timeout_s()) + " s)";
      });
    };
    if (!r.config.camera().empty()) {
      check(r.config.camera());
      return;
    }
    std::set<std::string> all(site_cameras.begin(), site_cameras.end());
    for (const auto& [cam, last] : camera_last_seen) all.insert(cam);
    for (const std::string& cam : all) check(cam);
  }

  void targetGone(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    if (st.cause.alarm) clear(r, st.cause, t, "target gone");
    if (r.config.kind() == config::RULE_TARGET_LOST && st.zone.inside &&
        s.last_seen - st.zone.since >= r.debounce) {
      fire(r, st.cause, {s.id, nullptr}, t, [&](Alarm& a) {
        fillTarget(a, s);
        a.evidence.value = toSeconds(s.last_seen - st.zone.since);
        a.message = "target " + std::to_string(s.id) + " lost in zone '" + r.place_id + "'";
      });
    }
    st = TargetRuleState{};
  }

  void closeSchedule(RuleRuntime& r, Nanos t) {
    for (TargetRuleState& st : r.targets) {
      if (st.cause.alarm) clear(r, st.cause, t, "outside schedule");
    }
    if (r.crowd.alarm) clear(r, r.crowd, t, "outside schedule");
    for (auto& [cam, c] : r.cameras) {
      if (c.alarm) clear(r, c, t, "outside schedule");
    }
  }

  std::vector<Alarm> run(const Targets* targets, std::int64_t time_ns,
                              const StepContext& context);
};

Engine::Engine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Engine::Engine(Engine&&) noexcept = default;
Engine& Engine::operator=(Engine&&) noexcept = default;
Engine::~Engine() = default;

std::size_t Engine::ruleCount() const { return impl_->rules.size(); }

Expected<Engine> Engine::create(const config::Site& site, EngineOptions options) {
  config::Diagnostics problems;
  config::checkAlarmRules(site, config::Locations{}, &problems);
  if (!problems.empty()) return siteError(problems);
  if (options.update_period_s <= 0 || options.absent_grace_s < 0 || options.path_length < 0 ||
      options.min_target_age_s < 0 || options.duplicate_radius_m < 0) {
    return Error{"options", "update_period_s must be > 0; absent_grace_s, path_length, min_target_age_s and "
                            "duplicate_radius_m >= 0"};
  }
  // From here on the site is as checkAlarmRules wants it: every id a rule
  // names exists, every setting is in range.
  auto impl = std::make_unique<Impl>(options);
  std::map<std::string, int> zone_index;
  for (const config::Zone& z : site.zones()) {
    zone_index.emplace(z.id(), static_cast<int>(impl->zones.size()));
    std::vector<Vec2> pts;
    for (const config::Point2D& p : z.points()) pts.push_back({p.x(), p.y()});
    impl->zones.emplace_back(std::move(pts));
  }
  std::map<std::string, Segment> tripwires;
  for (const config::Tripwire& w : site.tripwires()) {
    tripwires.emplace(w.id(), Segment{{w.a().x(), w.a().y()}, {w.b().x(), w.b().y()}});
  }
  for (const config::Camera& c : site.cameras()) {
    if (c.enabled()) impl->site_cameras.push_back(c.id());
  }
  for (int i = 0; i < site.rules_size(); ++i) {
    const config::Rule& rule = site.rules(i);
    RuleRuntime r;
    r.config = rule;
    r.id = rule.id();
    r.kind_name = ruleKindName(rule.kind());
    if (needsZone(rule.kind())) {
      r.zone = zone_index.at(rule.zone());
      r.place_id = rule.zone();
    }
    if (rule.kind() == config::RULE_TRIPWIRE) {
      r.tripwire = tripwires.at(rule.tripwire());
      r.tripwire_line = Line(r.tripwire);
      r.place_id = rule.tripwire();
    }
    r.severity = severityOf(rule.severity());
    std::string schedule_error;
    auto schedule = DailySchedule::parse(rule.schedule(), &schedule_error);
    if (!schedule) {  // "schedule[k]: what": cannot be after checkAlarmRules, which wants the same HH:MM
      const std::size_t colon = schedule_error.find(':');
      return Error{"rules[" + std::to_string(i) + "]." + schedule_error.substr(0, colon),
                   schedule_error.substr(colon + 2)};
    }
    r.schedule = std::move(*schedule);
    r.debounce = fromSeconds(rule.debounce_s());
    r.cooldown = fromSeconds(rule.cooldown_s());
    r.dwell = fromSeconds(rule.dwell_s());
    r.timeout = fromSeconds(rule.timeout_s());
    r.hysteresis = rule.hysteresis();
    impl->rules.push_back(std::move(r));
  }
  return Engine(std::move(impl));
}

std::vector<Alarm> Engine::step(const Targets& targets, std::int64_t time_ns,
                                     const StepContext& context) {
  return impl_->run(&targets, time_ns, context);
}

std::vector<Alarm> Engine::tick(std::int64_t time_ns, const StepContext& context) {
  return impl_->run(nullptr, time_ns, context);
}

std::vector<Alarm> Engine::Impl::run(const Targets* targets, std::int64_t time_ns,
                                          const StepContext& context) {
  Impl& m = *this;
  std::vector<Alarm> changes;
  m.out = &changes;
  const Nanos t = time_ns;
  if (m.first_step_ns == kNever) m.first_step_ns = t;
  m.slots.beginStep();

  const LocalTime local = localTime(t, context.utc_offset_s);
  for (RuleRuntime& r : m.rules) {
    const bool open = r.schedule.active(local);
    if (r.open && !open) m.closeSchedule(r, t);
    r.open = open;
  }
  for (const CameraSeen& c : context.cameras) {
    auto [it, fresh] = m.camera_last_seen.emplace(c.camera_id, c.last_seen_ns);
    if (!fresh) it->second = std::max(it->second, c.last_seen_ns);
  }

  if (targets) {
    for (const Target& target : *targets) {
      if (target.state != TargetState::Tentative) m.slots.bind(target, t);
    }
    m.slots.sweepAbsent(t, fromSeconds(m.options.absent_grace_s));
  }
  for (RuleRuntime& r : m.rules) r.targets.resize(m.slots.size());  // by slot

  for (RuleRuntime& r : m.rules) {
    switch (r.config.kind()) {
      case config::RULE_ZONE_INTRUSION:
        for (const std::size_t i : m.slots.present()) {
          m.current_slot = i;
          m.zoneIntrusion(r, i, t);
        }
        break;
      case config::RULE_LOITERING:
        for (const std::size_t i : m.slots.present()) {
          m.current_slot = i;
          m.loitering(r, i, t);
        }
        break;
      case config::RULE_SPEED:
        for (const std::size_t i : m.slots.present()) {
          m.current_slot = i;
          m.speed(r, i, t);
        }
        break;
      case config::RULE_TRIPWIRE:
        for (const std::size_t i : m.slots.present()) m.tripwire(r, i, t);
        break;
      case config::RULE_TARGET_LOST:
        for (const std::size_t i : m.slots.present()) {
          m.updateMembership(r, r.targets[i].zone, m.slots[i].pos, t);
        }
        break;
      case config::RULE_CROWDING:
        m.current_slot = Impl::kNoSlot;
        m.crowding(r, t);
        break;
      case config::RULE_CAMERA_HEALTH:
        m.current_slot = Impl::kNoSlot;
        m.cameraHealth(r, t);
        break;
    }
  }
  m.current_slot = Impl::kNoSlot;
  for (const std::size_t i : m.slots.gone()) {
    for (RuleRuntime& r : m.rules) m.targetGone(r, i, t);
    m.slots.release(i);
  }
  m.out = nullptr;
  return changes;
}

std::vector<Alarm> Engine::activeAlarms() const {
  std::vector<Alarm> active;
  for (const RuleRuntime& r : impl_->rules) {
    for (const TargetRuleState& st : r.targets) {
      if (st.cause.alarm) active.push_back(*st.cause.alarm);
    }
    if (r.crowd.alarm) active.push_back(*r.crowd.alarm);
    for (const auto& [cam, c] : r.cameras) {
      if (c.alarm) active.push_back(*c.alarm);
    }
  }
  return active;
}

}  // namespace panoptes::alarm
