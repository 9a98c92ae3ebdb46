#include "panoptes/eval/events.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <tuple>

#include "panoptes/common/time.hpp"

namespace panoptes::eval {

std::string eventKindOf(const std::string& rule_kind, msg::AlarmState state) {
  if (rule_kind == "zone_intrusion") return state == msg::RAISED ? "zone_enter" : state == msg::CLEARED ? "zone_exit" : "";
  if (state != msg::RAISED) return "";
  if (rule_kind == "speed") return "running";
  return rule_kind;  // tripwire, loitering, camera_health, crowding, ...
}

ReportedAlarm reportedAlarm(const msg::Alarm& a, std::int64_t start_ns) {
  ReportedAlarm r;
  r.time_s = toSeconds(a.time_ns() - start_ns);
  r.rule_id = a.rule_id();
  r.kind = eventKindOf(a.rule_kind(), a.state());
  if (a.rule_kind() == "camera_health" && a.evidence().cameras_size() > 0) r.camera = a.evidence().cameras(0);
  r.direction = a.evidence().direction();
  r.x = a.where().x();
  r.y = a.where().y();
  r.alarm_id = a.alarm_id();
  return r;
}

std::vector<ExpectedAlarm> expectedAlarms(const sim::World& world, bool with_zone_exits) {
  std::vector<ExpectedAlarm> out;
  for (const auto& e : world.expectedEvents()) {
    if (e.rule_id.empty() || (e.kind == "zone_exit" && !with_zone_exits)) continue;
    ExpectedAlarm x;
    x.time_s = e.time_s;
    x.rule_id = e.rule_id;
    x.kind = e.kind;
    x.walker_id = e.walker_id;
    x.direction = e.direction;
    x.x = e.position.x;
    x.y = e.position.y;
    x.has_place = true;
    out.push_back(std::move(x));
  }
  return out;
}

namespace {

bool answers(const ExpectedAlarm& e, const ReportedAlarm& a, const EventOptions& o) {
  if (a.rule_id != e.rule_id || a.kind != e.kind) return false;
  if (!e.direction.empty() && a.direction != e.direction) return false;
  if (!e.camera.empty() && a.camera != e.camera) return false;
  if (e.walker_id != 0 && a.walker_id != 0 && a.walker_id != e.walker_id) return false;
  return a.time_s >= e.time_s - o.early_s && a.time_s <= e.time_s + o.late_s;
}

}  // namespace

EventReport matchEvents(const std::vector<ExpectedAlarm>& events, const std::vector<ReportedAlarm>& alarms,
                        const sim::World* world, const EventOptions& o) {
  EventReport r;
  std::vector<std::size_t> order(events.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return events[a].time_s < events[b].time_s; });
  const double last_counted = o.until_s - o.late_s;
  std::vector<char> used(alarms.size(), 0);
  // (rule, kind, walker or camera) -> time of its answered event
  std::map<std::tuple<std::string, std::string, std::uint32_t, std::string>, double> answered;
  for (std::size_t i : order) {
    const ExpectedAlarm& e = events[i];
    int best = -1;
    double best_key = 0;
    for (std::size_t k = 0; k < alarms.size(); ++k) {
      const ReportedAlarm& a = alarms[k];
      if (used[k] || !answers(e, a, o)) continue;
      const bool by_id = e.walker_id != 0 && a.walker_id != 0;
      const double key = by_id || !e.has_place ? a.time_s : std::hypot(a.x - e.x, a.y - e.y);
      if (best < 0 || key < best_key) {
        best = static_cast<int>(k);
        best_key = key;
      }
    }
    const bool counted = e.time_s >= o.from_s && e.time_s <= last_counted;
    if (best >= 0) {
      used[static_cast<std::size_t>(best)] = 1;
      answered[{e.rule_id, e.kind, e.walker_id, e.camera}] = e.time_s;
    }
    if (!counted) continue;
    EventResult res;
    res.event = e;
    res.index = static_cast<int>(i);
    res.alarm = best;
    if (best >= 0) {
      res.delay_s = alarms[static_cast<std::size_t>(best)].time_s - e.time_s;
      ++r.matched;
    } else {
      ++r.missed;
    }
    r.expected.push_back(res);
  }
  for (std::size_t k = 0; k < alarms.size(); ++k) {
    const ReportedAlarm& a = alarms[k];
    if (used[k] || a.kind.empty() || a.time_s < o.from_s || a.time_s > last_counted) continue;
    // The walkers it may be about; a duplicate when each had its event answered before.
    std::vector<std::uint32_t> about;
    if (a.walker_id != 0) {
      about.push_back(a.walker_id);
    } else if (world != nullptr && a.camera.empty()) {
      const int frame = static_cast<int>(std::lround(a.time_s * world->fps()));
      if (frame >= 0 && frame < world->frameCount())
        for (const auto& w : world->walkers(frame))
          if (w.present && std::hypot(a.x - w.position.x, a.y - w.position.y) < o.same_walker_m) about.push_back(w.id);
    }
    bool duplicate = !about.empty() || !a.camera.empty();
    for (std::uint32_t w : about) {
      const auto it = answered.find({a.rule_id, a.kind, w, ""});
      duplicate = duplicate && it != answered.end() && it->second < a.time_s;
    }
    if (!a.camera.empty()) {
      const auto it = answered.find({a.rule_id, a.kind, 0, a.camera});
      duplicate = it != answered.end() && it->second < a.time_s;
    }
    (duplicate ? r.duplicates : r.false_alarms).push_back(static_cast<int>(k));
  }
  return r;
}

}  // namespace panoptes::eval
