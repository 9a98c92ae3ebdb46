#include "panoptes/console/site_state.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string_view>

namespace panoptes::console {

namespace {

constexpr std::size_t kMaxPendingAcks = 1000;  // acks for alarms not seen (yet): beyond, the oldest go
constexpr std::size_t kMaxPathPoints = 600;     // per target, whatever path_s says

std::string fmtSeconds(Nanos ns) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", toSeconds(ns));
  return buf;
}

}  // namespace

std::string severityName(msg::Severity s) {
  switch (s) {
    case msg::INFO: return "info";
    case msg::WARNING: return "warning";
    case msg::CRITICAL: return "critical";
    default: return "unspecified";
  }
}

// ---------------------------------------------------------------- Histogram

Histogram::Histogram(std::vector<double> bounds_s) : bounds_(std::move(bounds_s)), counts_(bounds_.size() + 1, 0) {
  std::sort(bounds_.begin(), bounds_.end());
}

void Histogram::observe(double seconds) {
  if (!std::isfinite(seconds)) return;
  const auto it = std::lower_bound(bounds_.begin(), bounds_.end(), seconds);  // le: bound >= value
  ++counts_[static_cast<std::size_t>(it - bounds_.begin())];
  sum_ += seconds;
  ++count_;
}

std::vector<double> processingBuckets() {
  return {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0};
}

// ---------------------------------------------------------------- SiteState

SiteState::SiteState(SiteMap map, Settings settings, Nanos started_ns)
    : map_(std::move(map)), settings_(std::move(settings)), started_ns_(started_ns) {
  for (const auto& id : settings_.cameras) cameras_[id];
}

std::string SiteState::onStatus(const msg::NodeStatus& status, std::string_view key, Nanos now) {
  if (key != status.node_id()) {
    ++refusals_["status_key"];
    return "status of node '" + status.node_id() + "' under the key '" + std::string(key) + "'";
  }
  if (!status.camera_id().empty() && !cameras_.count(status.camera_id())) {
    ++refusals_["status_camera"];
    return "status for camera '" + status.camera_id() + "', which the site does not name";
  }
  statuses_[status.node_id()] = status;
  status_seen_[status.node_id()] = now;
  if (statuses_.size() > kMaxNodes) {
    auto oldest = status_seen_.begin();
    for (auto it = status_seen_.begin(); it != status_seen_.end(); ++it)
      if (it->second < oldest->second) oldest = it;
    statuses_.erase(oldest->first);
    status_seen_.erase(oldest);
  }
  return {};
}

bool SiteState::nodeUp(const std::string& node_id, Nanos now) const {
  const auto s = statuses_.find(node_id);
  if (s == statuses_.end() || s->second.state() == msg::STOPPING) return false;
  return now - status_seen_.at(node_id) <= 3 * settings_.status_period;
}

bool SiteState::onTargets(const msg::Targets3D& targets, Nanos now) {
  ++steps_;
  last_targets_ = targets;
  last_targets_ns_ = now;
  std::set<std::uint64_t> live;
  for (const auto& t : targets.targets()) {
    if (t.state() == msg::TARGET_DELETED) continue;
    live.insert(t.global_id());
    auto& path = paths_[t.global_id()];
    path.push_back({targets.time_ns(), t.position().x(), t.position().y()});
    while (!path.empty() && (path.front().t < targets.time_ns() - settings_.path_window || path.size() > kMaxPathPoints))
      path.pop_front();
  }
  for (auto it = paths_.begin(); it != paths_.end();)
    it = live.count(it->first) ? std::next(it) : paths_.erase(it);
  ++targets_version_;
  return true;
}

MapTargets SiteState::targets() const {
  MapTargets out;
  out.set_time_ns(last_targets_.time_ns());
  out.set_step(last_targets_.step());
  out.set_received_ns(last_targets_ns_);
  for (const auto& t : last_targets_.targets()) {
    if (t.state() == msg::TARGET_DELETED) continue;
    MapTarget& m = *out.add_targets();
    m.set_id(t.global_id());
    *m.mutable_position() = t.position();
    *m.mutable_velocity() = t.velocity();
    m.set_state(t.state());
    *m.mutable_cameras() = t.cameras();
    m.set_residual_px(t.residual_px());
    m.set_height_m(t.height_m());
    const auto p = paths_.find(t.global_id());
    if (p == paths_.end()) continue;
    for (const auto& q : p->second) {
      auto& pt = *m.add_path();
      pt.set_x(q.x);
      pt.set_y(q.y);
    }
  }
  return out;
}

std::size_t SiteState::lastStepTargets() const {
  std::size_t n = 0;
  for (const auto& t : last_targets_.targets())
    n += t.state() == msg::TARGET_CONFIRMED || t.state() == msg::TARGET_COASTING ? 1 : 0;
  return n;
}

// ---------------------------------------------------------------- alarms

bool SiteState::onAlarm(const msg::Alarm& alarm, Nanos /*now*/) {
  auto [it, fresh] = alarms_.try_emplace(alarm.alarm_id());
  AlarmEntry& e = it->second;
  const bool was_active = !fresh && e.view.active();
  if (fresh) e.order = ++alarm_order_;
  // A late joiner's first message of an alarm may be its UPDATED or CLEARED.
  const auto key = std::make_pair(alarm.rule_id(), severityName(alarm.severity()));
  if (fresh) ++alarm_counts_[key].raised;
  if (!alarm.evidence().snapshot_jpeg().empty()) e.snapshot = alarm.evidence().snapshot_jpeg();
  msg::Alarm& kept = *e.view.mutable_alarm();
  kept = alarm;
  kept.mutable_evidence()->clear_snapshot_jpeg();
  e.view.set_has_snapshot(!e.snapshot.empty());
  e.view.set_active(alarm.state() != msg::CLEARED);
  if (alarm.state() == msg::CLEARED && e.view.cleared_ns() == 0) e.view.set_cleared_ns(alarm.time_ns());
  if (fresh && e.view.active()) ++alarm_counts_[key].active;
  if (was_active && !e.view.active()) --alarm_counts_[key].active;
  if (fresh) {
    const auto pending = pending_acks_.find(alarm.alarm_id());
    if (pending != pending_acks_.end()) {
      for (const auto& a : pending->second) attachAck(e, a);
      pending_acks_.erase(pending);
    }
  }
  trimRecent();
  ++alarms_version_;
  return true;
}

void SiteState::trimRecent() {
  std::vector<std::pair<std::uint64_t, std::string>> cleared;
  for (const auto& [id, e] : alarms_)
    if (!e.view.active()) cleared.emplace_back(e.order, id);
  if (cleared.size() <= settings_.recent_alarms) return;
  std::sort(cleared.begin(), cleared.end());
  for (std::size_t i = 0; i + settings_.recent_alarms < cleared.size(); ++i) alarms_.erase(cleared[i].second);
}

std::string SiteState::checkAck(const msg::AlarmAck& ack) {
  if (ack.ack_id().empty()) return "ack has no ack_id";
  if (ack.alarm_id().empty()) return "ack has no alarm_id";
  if (ack.kind() != msg::ACKNOWLEDGE && ack.kind() != msg::COMMENT) return "ack kind is neither ACKNOWLEDGE nor COMMENT";
  if (ack.user().empty()) return "ack has no user";
  if (ack.comment().size() > kMaxCommentBytes)
    return "comment of " + std::to_string(ack.comment().size()) + " bytes (at most " + std::to_string(kMaxCommentBytes) + ")";
  if (ack.kind() == msg::COMMENT && ack.comment().empty()) return "comment is empty";
  return {};
}

void SiteState::attachAck(AlarmEntry& e, const msg::AlarmAck& ack) {
  auto& acks = *e.view.mutable_acks();
  *acks.Add() = ack;
  std::sort(acks.begin(), acks.end(), [](const msg::AlarmAck& a, const msg::AlarmAck& b) {
    return a.time_ns() != b.time_ns() ? a.time_ns() < b.time_ns() : a.ack_id() < b.ack_id();
  });
  // The first acknowledgement is the one that counts.
  for (const auto& a : acks) {
    if (a.kind() != msg::ACKNOWLEDGE) continue;
    e.view.set_acknowledged(true);
    e.view.set_acknowledged_by(a.user());
    e.view.set_acknowledged_ns(a.time_ns());
    break;
  }
}

bool SiteState::onAck(const msg::AlarmAck& ack) {
  if (!checkAck(ack).empty() || ack_ids_.count(ack.ack_id())) return false;
  ack_ids_.insert(ack.ack_id());
  ++ack_counts_[ack.kind() == msg::ACKNOWLEDGE ? "acknowledge" : "comment"];
  const auto it = alarms_.find(ack.alarm_id());
  if (it == alarms_.end()) {
    std::size_t pending = 0;
    for (const auto& [id, v] : pending_acks_) pending += v.size();
    if (pending >= kMaxPendingAcks) pending_acks_.erase(pending_acks_.begin());
    pending_acks_[ack.alarm_id()].push_back(ack);
    return true;
  }
  attachAck(it->second, ack);
  ++alarms_version_;
  return true;
}

AlarmList SiteState::alarms() const {
  std::vector<const AlarmEntry*> all;
  for (const auto& [id, e] : alarms_) all.push_back(&e);
  // Active first, then the most recent.
  std::sort(all.begin(), all.end(), [](const AlarmEntry* a, const AlarmEntry* b) {
    if (a->view.active() != b->view.active()) return a->view.active();
    return a->order > b->order;
  });
  AlarmList out;
  std::uint32_t active = 0, unacked = 0;
  for (const auto* e : all) {
    *out.add_alarms() = e->view;
    active += e->view.active() ? 1 : 0;
    unacked += e->view.acknowledged() ? 0 : 1;
  }
  out.set_active(active);
  out.set_unacknowledged(unacked);
  return out;
}

std::optional<AlarmView> SiteState::alarm(const std::string& alarm_id) const {
  const auto it = alarms_.find(alarm_id);
  if (it == alarms_.end()) return std::nullopt;
  return it->second.view;
}

std::string SiteState::snapshot(const std::string& alarm_id) const {
  const auto it = alarms_.find(alarm_id);
  return it == alarms_.end() ? std::string() : it->second.snapshot;
}

std::map<std::pair<std::string, std::string>, SiteState::AlarmCount> SiteState::alarmCounts() const {
  return alarm_counts_;
}

std::map<std::string, std::uint64_t> SiteState::ackCounts() const { return ack_counts_; }

// ---------------------------------------------------------------- cameras

// A camera is as fresh as the newest frame the console has heard of, by
// its capture time (the camera's clock), and since it first heard of it
// (its own clock). A tracker behind (its queue full on a busy host) reports
// frames older than those a viewer's page brought in directly: those say
// nothing new, and counting their arrival kept a camera that had died up
// for as long as the tracker was behind. A capture far older than the
// newest is a camera restarted with its clock set back: it starts afresh.
void SiteState::heardOf(Camera& c, Nanos capture_ns, Nanos now) {
  constexpr Nanos kClockSetBack = 10 * kNsPerSecond;
  const bool older = capture_ns > 0 && capture_ns <= c.last_capture_ns;
  if (older && c.last_capture_ns - capture_ns < kClockSetBack) return;
  c.last_frame_ns = std::max(c.last_frame_ns, now);
  if (capture_ns > 0) c.last_capture_ns = capture_ns;
}

void SiteState::onFrame(const std::string& camera, std::uint64_t seq, Nanos capture_ns, std::uint32_t width,
                        std::uint32_t height, Nanos now) {
  const auto it = cameras_.find(camera);
  if (it == cameras_.end()) return;  // not a camera of the site
  Camera& c = it->second;
  heardOf(c, capture_ns, now);
  c.seq = seq;
  c.width = width;
  c.height = height;
}

void SiteState::onTracks(const msg::Tracks2D& tracks, Nanos now) {
  const auto it = cameras_.find(tracks.camera_id());
  if (it == cameras_.end()) return;
  Camera& c = it->second;
  // The tracker takes every frame: its output says the camera delivers,
  // and whether the picture changes (the console takes frames only while
  // a page shows the camera).
  heardOf(c, tracks.capture_time_ns(), now);
  if (tracks.same_picture_frames() == 0 || c.same_frames == 0) c.same_since = now;
  c.same_frames = std::uint64_t{tracks.same_picture_frames()} + 1;  // the tracker counts every frame
  std::uint32_t confirmed = 0;
  for (const auto& t : tracks.tracks()) confirmed += t.state() == msg::CONFIRMED ? 1 : 0;
  c.tracks = confirmed;
  if (tracks.processing_ns() > 0) c.processing.observe(toSeconds(tracks.processing_ns()));
}

CameraView SiteState::cameraView(const std::string& id, Nanos now) const {
  const Camera& c = cameras_.at(id);
  const Nanos timeout = settings_.timeoutOf(id);
  CameraView v;
  v.set_id(id);
  v.set_timeout_s(toSeconds(timeout));
  v.set_last_frame_ns(c.last_capture_ns);
  v.set_frame_seq(c.seq);
  v.set_tracks(c.tracks);
  v.set_width(c.width);
  v.set_height(c.height);
  const auto cam = statuses_.find("camera-" + id);
  const bool cam_up = nodeUp("camera-" + id, now);
  if (cam != statuses_.end()) {
    const auto fps = cam->second.metrics().find("fps");
    v.set_fps(fps != cam->second.metrics().end() ? fps->second : 0);
  }
  const auto trk = statuses_.find("tracker-" + id);
  if (trk != statuses_.end()) {
    const auto fps = trk->second.metrics().find("fps");
    v.set_tracker_fps(fps != trk->second.metrics().end() ? fps->second : 0);
  }
  if (c.last_frame_ns == 0) {
    // Nothing yet. A camera node that runs and has sent no frame is waiting
    // for its source (a scheduled synthetic scene, a stream connecting).
    bool waiting = false;
    if (cam_up) {
      const auto frames = cam->second.metrics().find("frames");
      waiting = frames != cam->second.metrics().end() && frames->second == 0;
    }
    if (waiting) {
      v.set_health(CAMERA_WAITING);
      v.set_reason("its node runs; its source has not started");
    } else if (now - started_ns_ < timeout) {
      v.set_health(CAMERA_WAITING);
      v.set_reason("no frame yet");
    } else {
      v.set_health(CAMERA_DOWN);
      v.set_reason(cam_up ? "no frame received" : "no frame received and no status from camera-" + id);
    }
    return v;
  }
  const Nanos silent = now - c.last_frame_ns;
  if (silent > timeout) {
    v.set_health(CAMERA_DOWN);
    // What the console hears of a camera comes through its tracker (and
    // its own frames only while a page shows it): name the one that is silent.
    const std::string who = !cam_up                              ? "; camera-" + id + " is not reporting"
                            : !nodeUp("tracker-" + id, now) ? "; tracker-" + id + " is not reporting"
                                                                 : "";
    v.set_reason("no frame for " + fmtSeconds(silent) + who);
  } else if (settings_.frozen_check && c.same_frames >= 2 && now - c.same_since > timeout) {
    v.set_health(CAMERA_FROZEN);
    v.set_reason("the same picture for " + fmtSeconds(now - c.same_since) + " (" + std::to_string(c.same_frames) +
                 " frames)");
  } else {
    v.set_health(CAMERA_UP);
  }
  return v;
}

Health SiteState::health(Nanos now) const {
  Health h;
  h.set_time_ns(now);
  for (const auto& id : settings_.cameras) *h.add_cameras() = cameraView(id, now);
  for (const auto& [id, s] : statuses_) {
    NodeView& n = *h.add_nodes();
    *n.mutable_status() = s;
    n.set_up(nodeUp(id, now));
    n.set_age_s(toSeconds(now - status_seen_.at(id)));
  }
  std::vector<std::string> missing;
  h.set_ready(ready(now, &missing));
  for (auto& m : missing) h.add_missing_nodes(std::move(m));
  return h;
}

bool SiteState::ready(Nanos now, std::vector<std::string>* missing) const {
  bool ok = true;
  for (const auto& id : settings_.expected_nodes) {
    if (nodeUp(id, now)) continue;
    ok = false;
    if (missing) missing->push_back(id);
  }
  return ok;
}

SiteState::CameraFigures SiteState::cameraFigures(const std::string& camera) const {
  const auto it = cameras_.find(camera);
  if (it == cameras_.end()) return {};
  return {&it->second.processing, it->second.last_capture_ns};
}

}  // namespace panoptes::console
