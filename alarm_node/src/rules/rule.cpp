#include "rules/rule.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace panoptes::alarm {

std::vector<Alarm> Rule::schedule(LocalTime local, Nanos t) {
  const bool open = schedule_.active(local);
  std::vector<Alarm> out;
  if (life_.open() && !open) {
    for (Cause& c : targets_) {
      if (c.alarm) out.push_back(life_.clear(c, t, "outside schedule"));
    }
    for (auto& [name, c] : named_) {
      if (c.alarm) out.push_back(life_.clear(c, t, "outside schedule"));
    }
  }
  if (!open) {  // restored alarms of a closed rule end at once
    for (auto& [id, a] : restored_targets_) out.push_back(endRestored(std::move(a), t, "outside schedule"));
    for (auto& [name, a] : restored_named_) out.push_back(endRestored(std::move(a), t, "outside schedule"));
    restored_targets_.clear();
    restored_named_.clear();
  }
  life_.setOpen(open);
  return out;
}

std::vector<Alarm> Rule::step(const StepInput& in) {
  targets_.resize(in.slots.size());
  resizeTargets(in.slots.size());
  std::vector<Alarm> out = adoptRestored(in);
  for (Alarm& a : evaluate(in)) out.push_back(std::move(a));
  for (Alarm& a : expireRestored(in)) out.push_back(std::move(a));
  return out;
}

bool Rule::adopt(Alarm alarm, const std::string& cause) {
  switch (keeps()) {
    case Keeps::Nothing: return false;
    case Keeps::PerTarget: {
      std::uint64_t id = 0;
      const char* end = cause.data() + cause.size();
      if (cause.size() < 2 || cause[0] != 't') return false;
      const auto [at, ec] = std::from_chars(cause.data() + 1, end, id);
      if (ec != std::errc() || at != end) return false;
      restored_targets_[id] = std::move(alarm);
      return true;
    }
    case Keeps::NamedOnTargets:
    case Keeps::Named:
      if (!watches(cause)) return false;
      restored_named_[cause] = std::move(alarm);
      return true;
  }
  return false;
}

Alarm Rule::endRestored(Alarm a, Nanos t, const std::string& reason) {
  a.state = AlarmState::Cleared;
  a.time_ns = t;
  a.message = "ended (" + reason + "): " + a.message;
  return a;
}

void Rule::seed(Cause& c, Alarm a) const {
  // As if it had been active all along: its condition held since before
  // its raise, its last message was the restored one.
  c.condition = true;
  c.condition_since = a.raised_time_ns - life_.rule().debounce;
  c.last_update_ns = a.time_ns;
  c.alarm = std::make_unique<Alarm>(std::move(a));
}

std::vector<Alarm> Rule::adoptRestored(const StepInput& in) {
  std::vector<Alarm> out;
  if (!restored_targets_.empty() && in.has_targets) {
    for (const std::size_t i : in.slots.present()) {
      const auto r = restored_targets_.find(in.slots[i].id);
      if (r == restored_targets_.end()) continue;
      Cause& c = targets_[i];
      if (c.alarm) {  // cannot be (a new alarm needs its debounce first), but never two of one cause
        out.push_back(endRestored(std::move(r->second), in.t, "replaced"));
      } else {
        seed(c, std::move(r->second));
        restoreTarget(i, *c.alarm);
      }
      restored_targets_.erase(r);
    }
  }
  if (!restored_named_.empty() && (keeps() == Keeps::Named || in.has_targets)) {
    for (auto& [name, a] : restored_named_) {
      Cause& c = named_[name];
      if (c.alarm) {
        out.push_back(endRestored(std::move(a), in.t, "replaced"));
        continue;
      }
      restoreNamed(name, a);
      seed(c, std::move(a));
    }
    restored_named_.clear();
  }
  return out;
}

std::vector<Alarm> Rule::expireRestored(const StepInput& in) {
  std::vector<Alarm> out;
  if (restored_targets_.empty() || !in.has_targets ||
      in.t - in.first_targets_ns < fromSeconds(in.options.restore_grace_s))
    return out;
  for (auto& [id, a] : restored_targets_)
    out.push_back(endRestored(std::move(a), in.t, "target gone while the alarm node was down"));
  restored_targets_.clear();
  return out;
}

std::vector<Alarm> Rule::targetGone(const StepInput& in, std::size_t slot) {
  std::vector<Alarm> out;
  Cause& c = targets_[slot];
  if (c.alarm) out.push_back(life_.clear(c, in.t, "target gone"));
  for (Alarm& a : raiseWhenGone(in, slot)) out.push_back(std::move(a));
  c = Cause{};
  forget(slot);
  return out;
}

std::vector<Alarm> Rule::activeAlarms() const {
  std::vector<Alarm> out;
  for (const Cause& c : targets_) {
    if (c.alarm) out.push_back(*c.alarm);
  }
  for (const auto& [name, c] : named_) {
    if (c.alarm) out.push_back(*c.alarm);
  }
  for (const auto& [id, a] : restored_targets_) out.push_back(a);
  for (const auto& [name, a] : restored_named_) out.push_back(a);
  return out;
}

bool Rule::targetMayRaise(const StepInput& in, std::size_t slot, const std::vector<Cause>* same_rule) {
  const Slot& s = in.slots[slot];
  if (!s.measured || in.t - s.first_seen < fromSeconds(in.options.min_target_age_s)) return false;
  const double radius = in.options.duplicate_radius_m;
  if (radius <= 0 || !same_rule || !s.born_near) return true;
  return !in.slots.anyWithin(s.pos, radius, slot, [&](std::size_t k) { return (*same_rule)[k].alarm != nullptr; });
}

void fillTarget(Alarm& a, const Slot& s, const EngineOptions& options) {
  a.target_ids.assign(1, s.id);
  a.where = s.position;
  a.evidence.cameras = s.cameras;
  a.evidence.path.clear();
  if (a.state == AlarmState::Updated && !options.path_in_updates) return;
  a.evidence.path.assign(s.path.begin(), s.path.end());
}

std::string oneDecimal(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

}  // namespace panoptes::alarm
