#include "rules/rule.hpp"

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
  life_.setOpen(open);
  return out;
}

std::vector<Alarm> Rule::step(const StepInput& in) {
  targets_.resize(in.slots.size());
  resizeTargets(in.slots.size());
  return evaluate(in);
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
  return out;
}

bool Rule::targetMayRaise(const StepInput& in, std::size_t slot, const std::vector<Cause>* same_rule) {
  const Slot& s = in.slots[slot];
  if (!s.measured || in.t - s.first_seen < fromSeconds(in.options.min_target_age_s)) return false;
  const double radius = in.options.duplicate_radius_m;
  if (radius <= 0 || !same_rule || !s.born_near) return true;
  for (std::size_t k = 0; k < in.slots.size(); ++k) {
    const Slot& other = in.slots[k];
    if (k == slot || !other.used || !(*same_rule)[k].alarm) continue;
    if (std::hypot(other.pos.x - s.pos.x, other.pos.y - s.pos.y) <= radius) return false;
  }
  return true;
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
