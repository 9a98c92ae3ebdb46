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
#include "lifecycle.hpp"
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

struct RuleRuntime {
  explicit RuleRuntime(RuleInfo info) : life(std::move(info)) {}
  config::Rule config;
  Lifecycle life;                // id, kind, severity, place, debounce, cooldown; open
  int zone = -1;                 // index into Impl::zones
  Segment tripwire;
  Line tripwire_line;            // the same, with its normal precomputed
  DailySchedule schedule;
  Nanos dwell = 0;
  Nanos timeout = 0;
  double hysteresis = 0;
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

  // targetMayRaise as advance() asks it: only when a RAISED is due.
  auto mayRaise(const RuleRuntime& r, std::size_t i, Nanos t) const {
    return [this, &r, i, t] { return targetMayRaise(r, i, t); };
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

  std::optional<Alarm> zoneIntrusion(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const bool in = updateMembership(r, st.zone, s.pos, t);
    if (!in && st.cause.idle()) return std::nullopt;
    return r.life.advance(st.cause, {s.id, nullptr}, in, false, t, "left the zone", mayRaise(r, i, t), [&](Alarm& a) {
      fillTarget(a, s);
      a.message = "target " + std::to_string(s.id) + " in zone '" + r.life.rule().place_id + "'";
    });
  }

  std::optional<Alarm> loitering(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const bool in = updateMembership(r, st.zone, s.pos, t);
    const bool cond = in && t - st.zone.since >= r.dwell;
    if (!cond && st.cause.idle()) return std::nullopt;
    return r.life.advance(st.cause, {s.id, nullptr}, cond, false, t, "left the zone", mayRaise(r, i, t), [&](Alarm& a) {
      fillTarget(a, s);
      const double dwell = toSeconds(t - st.zone.since);
      a.evidence.value = dwell;
      a.evidence.threshold = r.config.dwell_s();
      a.message = "target " + std::to_string(s.id) + " loitering in zone '" + r.life.rule().place_id + "' for " +
                  number(dwell) + " s (limit " + number(r.config.dwell_s()) + " s)";
    });
  }

  std::optional<Alarm> speed(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const double v2 = s.velocity.x * s.velocity.x + s.velocity.y * s.velocity.y;
    const double limit = r.config.speed_mps();
    const double low = std::max(0.0, limit - r.hysteresis);
    const bool cond = st.cause.condition ? v2 >= low * low : v2 > limit * limit;
    if (!cond && st.cause.idle()) return std::nullopt;
    const double v = std::sqrt(v2);
    return r.life.advance(st.cause, {s.id, nullptr}, cond, false, t, "slowed down", mayRaise(r, i, t), [&](Alarm& a) {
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
  std::vector<Alarm> tripwire(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    const double d = r.tripwire_line.signedDistance(s.pos);
    const int side = (d > 0) - (d < 0);
    const double half_band = r.hysteresis / 2;
    const int banded = d > half_band ? 1 : d < -half_band ? -1 : 0;
    if (st.pending_side != 0) {
      if (banded == -st.pending_side) {
        st.pending_side = 0;  // went back before the crossing was confirmed
      } else if (banded == st.pending_side && t - st.pending_since >= r.life.rule().debounce &&
                 targetMayRaise(r, i, t)) {
        const int to = st.pending_side;
        st.pending_side = 0;
        st.last_side = to;
        return r.life.fire(st.cause, {s.id, nullptr}, t, [&](Alarm& a) {
          fillTarget(a, s);
          a.evidence.direction = directionName(to);
          a.evidence.value = std::hypot(s.velocity.x, s.velocity.y);
          a.message = "target " + std::to_string(s.id) + " crossed tripwire '" + r.life.rule().place_id + "' " +
                      directionName(to);
        });
      }
      return {};
    }
    if (st.last_side == 0) {
      st.last_side = side;  // first sight (0 only exactly on the line)
      return {};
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
    return {};
  }

  std::optional<Alarm> crowding(RuleRuntime& r, Nanos t) {
    for (const std::size_t i : slots.present()) updateMembership(r, r.targets[i].zone, slots[i].pos, t);
    std::vector<std::size_t> inside;
    for (std::size_t i = 0; i < slots.size(); ++i) {
      if (slots[i].used && !slots[i].gone && r.targets[i].zone.inside) inside.push_back(i);
    }
    const double count = static_cast<double>(inside.size());
    const double limit = r.config.max_count();
    const bool cond =
        r.crowd.condition ? count > limit * (1.0 - r.hysteresis) : count > limit;
    if (!cond && r.crowd.idle()) return std::nullopt;
    std::vector<std::uint64_t> ids;
    for (const std::size_t i : inside) ids.push_back(slots[i].id);
    std::sort(ids.begin(), ids.end());
    const bool changed = r.crowd.alarm && ids != r.crowd.alarm->target_ids;
    const std::string& zone = r.life.rule().place_id;
    return r.life.advance(r.crowd, {0, &zone}, cond, changed, t, "the crowd dispersed", [] { return true; },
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
              a.message = std::to_string(ids.size()) + " targets in zone '" + zone + "' (limit " +
                          std::to_string(r.config.max_count()) + ")";
            });
  }

  std::vector<Alarm> cameraHealth(RuleRuntime& r, Nanos t) {
    std::vector<Alarm> out;
    auto check = [&](const std::string& cam) {
      const auto seen = camera_last_seen.find(cam);
      const Nanos last = seen != camera_last_seen.end() ? seen->second : first_step_ns;
      const Nanos silence = t - last;
      const bool cond = silence >= r.timeout;
      Cause& c = r.cameras[cam];
      auto change = r.life.advance(c, {0, &cam}, cond, false, t, "camera seen again", [] { return true; }, [&](Alarm& a) {
        a.evidence.cameras.assign(1, cam);
        a.evidence.value = toSeconds(silence);
        a.evidence.threshold = r.config.timeout_s();
        a.message = "camera " + cam + " silent for " + number(toSeconds(silence)) + " s (limit " +
                    number(r.config.timeout_s()) + " s)";
      });
      if (change) out.push_back(std::move(*change));
    };
    if (!r.config.camera().empty()) {
      check(r.config.camera());
      return out;
    }
    std::set<std::string> all(site_cameras.begin(), site_cameras.end());
    for (const auto& [cam, last] : camera_last_seen) all.insert(cam);
    for (const std::string& cam : all) check(cam);
    return out;
  }

  std::vector<Alarm> targetGone(RuleRuntime& r, std::size_t i, Nanos t) {
    TargetRuleState& st = r.targets[i];
    const Slot& s = slots[i];
    std::vector<Alarm> out;
    if (st.cause.alarm) out.push_back(r.life.clear(st.cause, t, "target gone"));
    if (r.config.kind() == config::RULE_TARGET_LOST && st.zone.inside &&
        s.last_seen - st.zone.since >= r.life.rule().debounce) {
      for (Alarm& a : r.life.fire(st.cause, {s.id, nullptr}, t, [&](Alarm& a) {
             fillTarget(a, s);
             a.evidence.value = toSeconds(s.last_seen - st.zone.since);
             a.message = "target " + std::to_string(s.id) + " lost in zone '" + r.life.rule().place_id + "'";
           })) {
        out.push_back(std::move(a));
      }
    }
    st = TargetRuleState{};
    return out;
  }

  std::vector<Alarm> closeSchedule(RuleRuntime& r, Nanos t) {
    std::vector<Alarm> out;
    for (TargetRuleState& st : r.targets) {
      if (st.cause.alarm) out.push_back(r.life.clear(st.cause, t, "outside schedule"));
    }
    if (r.crowd.alarm) out.push_back(r.life.clear(r.crowd, t, "outside schedule"));
    for (auto& [cam, c] : r.cameras) {
      if (c.alarm) out.push_back(r.life.clear(c, t, "outside schedule"));
    }
    return out;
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
    RuleInfo info{.id = rule.id(),
                  .kind_name = ruleKindName(rule.kind()),
                  .severity = severityOf(rule.severity()),
                  .place_id = needsZone(rule.kind())                 ? rule.zone()
                              : rule.kind() == config::RULE_TRIPWIRE ? rule.tripwire()
                                                                     : std::string(),
                  .debounce = fromSeconds(rule.debounce_s()),
                  .cooldown = fromSeconds(rule.cooldown_s()),
                  .update_period = fromSeconds(options.update_period_s)};
    RuleRuntime r(std::move(info));
    r.config = rule;
    if (needsZone(rule.kind())) r.zone = zone_index.at(rule.zone());
    if (rule.kind() == config::RULE_TRIPWIRE) {
      r.tripwire = tripwires.at(rule.tripwire());
      r.tripwire_line = Line(r.tripwire);
    }
    std::string schedule_error;
    auto schedule = DailySchedule::parse(rule.schedule(), &schedule_error);
    if (!schedule) {  // "schedule[k]: what": cannot be after checkAlarmRules, which wants the same HH:MM
      const std::size_t colon = schedule_error.find(':');
      return Error{"rules[" + std::to_string(i) + "]." + schedule_error.substr(0, colon),
                   schedule_error.substr(colon + 2)};
    }
    r.schedule = std::move(*schedule);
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
  auto add = [&changes](std::vector<Alarm>&& more) {
    for (Alarm& a : more) changes.push_back(std::move(a));
  };
  const Nanos t = time_ns;
  if (m.first_step_ns == kNever) m.first_step_ns = t;
  m.slots.beginStep();

  const LocalTime local = localTime(t, context.utc_offset_s);
  for (RuleRuntime& r : m.rules) {
    const bool open = r.schedule.active(local);
    if (r.life.open() && !open) add(m.closeSchedule(r, t));
    r.life.setOpen(open);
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
          if (auto a = m.zoneIntrusion(r, i, t)) changes.push_back(std::move(*a));
        }
        break;
      case config::RULE_LOITERING:
        for (const std::size_t i : m.slots.present()) {
          if (auto a = m.loitering(r, i, t)) changes.push_back(std::move(*a));
        }
        break;
      case config::RULE_SPEED:
        for (const std::size_t i : m.slots.present()) {
          if (auto a = m.speed(r, i, t)) changes.push_back(std::move(*a));
        }
        break;
      case config::RULE_TRIPWIRE:
        for (const std::size_t i : m.slots.present()) add(m.tripwire(r, i, t));
        break;
      case config::RULE_TARGET_LOST:
        for (const std::size_t i : m.slots.present()) {
          m.updateMembership(r, r.targets[i].zone, m.slots[i].pos, t);
        }
        break;
      case config::RULE_CROWDING:
        if (auto a = m.crowding(r, t)) changes.push_back(std::move(*a));
        break;
      case config::RULE_CAMERA_HEALTH:
        add(m.cameraHealth(r, t));
        break;
    }
  }
  for (const std::size_t i : m.slots.gone()) {
    for (RuleRuntime& r : m.rules) add(m.targetGone(r, i, t));
    m.slots.release(i);
  }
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
