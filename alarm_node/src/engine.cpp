// The engine: the site's rules built once (each kind in rules/), then each
// step in order: schedules, cameras seen, the targets into the slot table
// (slots.hpp), every rule, and the targets gone in the step.
#include "panoptes/alarm/engine.hpp"

#include <algorithm>
#include <map>
#include <set>

#include "panoptes/common/config.hpp"
#include "rules/rule.hpp"
#include "slots.hpp"

namespace panoptes::alarm {
namespace {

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

// The zones, tripwires and cameras of a site, for its rules.
struct Places {
  std::map<std::string, Polygon> zones;
  std::map<std::string, Segment> tripwires;
  std::vector<std::string> cameras;  // enabled
};

Places placesOf(const config::Site& site) {
  Places places;
  for (const config::Zone& z : site.zones()) {
    std::vector<Vec2> pts;
    for (const config::Point2D& p : z.points()) pts.push_back({p.x(), p.y()});
    places.zones.emplace(z.id(), Polygon(std::move(pts)));
  }
  for (const config::Tripwire& w : site.tripwires()) {
    places.tripwires.emplace(w.id(), Segment{{w.a().x(), w.a().y()}, {w.b().x(), w.b().y()}});
  }
  for (const config::Camera& c : site.cameras()) {
    if (c.enabled()) places.cameras.push_back(c.id());
  }
  return places;
}

// The rule of its kind; the zone or tripwire it names exists
// (checkAlarmRules). Null for a rule without a kind.
std::unique_ptr<Rule> makeRule(RuleParts parts, const Places& places) {
  const config::RuleKind kind = parts.config.kind();
  const std::string zone = parts.config.zone();
  switch (kind) {
    case config::RULE_ZONE_INTRUSION: return zoneIntrusionRule(std::move(parts), places.zones.at(zone));
    case config::RULE_LOITERING: return loiteringRule(std::move(parts), places.zones.at(zone));
    case config::RULE_CROWDING: return crowdingRule(std::move(parts), places.zones.at(zone));
    case config::RULE_TARGET_LOST: return targetLostRule(std::move(parts), places.zones.at(zone));
    case config::RULE_SPEED: return speedRule(std::move(parts));
    case config::RULE_CAMERA_HEALTH: return cameraHealthRule(std::move(parts), places.cameras);
    case config::RULE_TRIPWIRE: {
      const Segment wire = places.tripwires.at(parts.config.tripwire());
      return tripwireRule(std::move(parts), wire);
    }
  }
  return nullptr;
}

}  // namespace

struct Engine::Impl {
  explicit Impl(const EngineOptions& o) : options(o), slots(o) {}

  std::vector<Alarm> run(const Targets* targets, Nanos t, const StepContext& context);

  EngineOptions options;
  std::vector<std::unique_ptr<Rule>> rules;
  SlotTable slots;
  std::map<std::string, Nanos> camera_last_seen;  // cameras of the site only (below)
  std::set<std::string> site_cameras;             // empty: the site names none, none is taken
  std::uint64_t foreign_cameras = 0;
  Nanos first_step_ns = kNever;
  Nanos first_targets_ns = kNever;  // the first step() (with targets)
  // Restored alarms no rule can take, and why: CLEARED at the first run.
  std::vector<std::pair<Alarm, std::string>> orphans;
};

Engine::Engine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Engine::Engine(Engine&&) noexcept = default;
Engine& Engine::operator=(Engine&&) noexcept = default;
Engine::~Engine() = default;

std::size_t Engine::ruleCount() const { return impl_->rules.size(); }
std::uint64_t Engine::foreignCameras() const { return impl_->foreign_cameras; }

Expected<Engine> Engine::create(const config::Site& site, EngineOptions options) {
  config::Diagnostics problems;
  config::checkAlarmRules(site, config::Locations{}, &problems);
  if (!problems.empty()) return siteError(problems);
  if (options.update_period_s <= 0 || options.absent_grace_s < 0 || options.path_length < 0 ||
      options.min_target_age_s < 0 || options.duplicate_radius_m < 0 || options.restore_grace_s < 0) {
    return Error{"options", "update_period_s must be > 0; absent_grace_s, path_length, min_target_age_s, "
                            "duplicate_radius_m and restore_grace_s >= 0"};
  }
  // From here on the site is as checkAlarmRules wants it: every id a rule
  // names exists, every setting is in range.
  auto impl = std::make_unique<Impl>(options);
  for (const auto& c : site.cameras()) impl->site_cameras.insert(c.id());
  const Places places = placesOf(site);
  for (int i = 0; i < site.rules_size(); ++i) {
    const config::Rule& rule = site.rules(i);
    const std::string field = "rules[" + std::to_string(i) + "]";
    std::string schedule_error;
    auto schedule = DailySchedule::parse(rule.schedule(), &schedule_error);
    if (!schedule) {  // "schedule[k]: what": cannot be after checkAlarmRules, which wants the same HH:MM
      const std::size_t colon = schedule_error.find(':');
      return Error{field + "." + schedule_error.substr(0, colon), schedule_error.substr(colon + 2)};
    }
    const bool zone_rule = rule.kind() == config::RULE_ZONE_INTRUSION || rule.kind() == config::RULE_LOITERING ||
                           rule.kind() == config::RULE_CROWDING || rule.kind() == config::RULE_TARGET_LOST;
    RuleInfo info{.id = rule.id(),
                  .kind_name = ruleKindName(rule.kind()),
                  .severity = severityOf(rule.severity()),
                  .place_id = zone_rule                              ? rule.zone()
                              : rule.kind() == config::RULE_TRIPWIRE ? rule.tripwire()
                                                                     : std::string(),
                  .debounce = fromSeconds(rule.debounce_s()),
                  .cooldown = fromSeconds(rule.cooldown_s()),
                  .update_period = fromSeconds(options.update_period_s)};
    auto made = makeRule({std::move(info), std::move(*schedule), rule}, places);
    if (!made) return Error{field + ".kind", "rule without a kind"};
    impl->rules.push_back(std::move(made));
  }
  return Engine(std::move(impl));
}

std::vector<Alarm> Engine::step(const Targets& targets, std::int64_t time_ns, const StepContext& context) {
  return impl_->run(&targets, time_ns, context);
}

std::vector<Alarm> Engine::tick(std::int64_t time_ns, const StepContext& context) {
  return impl_->run(nullptr, time_ns, context);
}

std::vector<Alarm> Engine::Impl::run(const Targets* targets, Nanos t, const StepContext& context) {
  std::vector<Alarm> changes;
  auto add = [&changes](std::vector<Alarm>&& more) {
    for (Alarm& a : more) changes.push_back(std::move(a));
  };
  if (first_step_ns == kNever) first_step_ns = t;
  if (targets && first_targets_ns == kNever) first_targets_ns = t;
  slots.beginStep();
  for (auto& [alarm, why] : orphans) changes.push_back(Rule::endRestored(std::move(alarm), t, why));
  orphans.clear();

  const LocalTime local = localTime(t, context.utc_offset_s);
  for (auto& rule : rules) add(rule->schedule(local, t));
  for (const CameraSeen& c : context.cameras) {
    // A camera the site does not name is no camera of this site: it is
    // neither watched (no health alarm for invented ids) nor remembered
    // (the map stays as large as the site).
    if (site_cameras.count(c.camera_id) == 0) {
      ++foreign_cameras;
      continue;
    }
    auto [it, fresh] = camera_last_seen.emplace(c.camera_id, c.last_seen_ns);
    if (!fresh) it->second = std::max(it->second, c.last_seen_ns);
  }
  if (targets) {
    for (const Target& target : *targets) {
      if (target.state != TargetState::Tentative) slots.bind(target, t);
    }
    slots.sweepAbsent(t, fromSeconds(options.absent_grace_s));
  }

  const StepInput in{.t = t,
                     .slots = slots,
                     .camera_last_seen = camera_last_seen,
                     .first_step_ns = first_step_ns,
                     .options = options,
                     .has_targets = targets != nullptr,
                     .first_targets_ns = first_targets_ns};
  for (auto& rule : rules) add(rule->step(in));
  for (const std::size_t i : slots.gone()) {
    for (auto& rule : rules) add(rule->targetGone(in, i));
    slots.release(i);
  }
  return changes;
}

std::vector<std::string> Engine::restore(std::vector<Alarm> active) {
  std::vector<std::string> notes;
  for (Alarm& a : active) {
    Rule* rule = nullptr;
    for (auto& r : impl_->rules)
      if (r->info().id == a.rule_id) rule = r.get();
    // "<rule_id>/<cause>/<raised_time_ns>": ids of rules, zones and cameras have no '/'.
    const std::string prefix = a.rule_id + "/";
    const std::size_t last = a.alarm_id.rfind('/');
    const std::string cause = a.alarm_id.rfind(prefix, 0) == 0 && last != std::string::npos && last > prefix.size()
                                  ? a.alarm_id.substr(prefix.size(), last - prefix.size())
                                  : std::string();
    std::string why;
    if (!rule) why = "rule '" + a.rule_id + "' is no longer in the site";
    else if (rule->info().kind_name != a.rule_kind)
      why = "rule '" + a.rule_id + "' is now " + rule->info().kind_name + ", was " + a.rule_kind;
    else if (a.state == AlarmState::Cleared) why = "it was cleared already";
    else if (cause.empty() || !rule->adopt(a, cause)) why = "its id names no cause the rule keeps alarms of";
    if (why.empty()) continue;
    notes.push_back("alarm " + a.alarm_id + ": " + why + "; it is cleared");
    impl_->orphans.emplace_back(std::move(a), why);
  }
  return notes;
}

std::vector<Alarm> Engine::activeAlarms() const {
  std::vector<Alarm> active;
  for (const auto& rule : impl_->rules) {
    for (Alarm& a : rule->activeAlarms()) active.push_back(std::move(a));
  }
  for (const auto& [a, why] : impl_->orphans) active.push_back(a);
  return active;
}

}  // namespace panoptes::alarm
