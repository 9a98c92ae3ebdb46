#include "alarm_node.hpp"

#include <ctime>
#include <filesystem>

#include <spdlog/spdlog.h>

namespace panoptes::alarm_node {

namespace {

int utcOffsetSeconds(std::int64_t wall_ns) {
  const std::time_t t = static_cast<std::time_t>(wall_ns / kNsPerSecond);
  std::tm local{};
  localtime_r(&t, &local);
  return static_cast<int>(local.tm_gmtoff);
}

const config::Site& siteOf(const NodeContext& ctx) {
  if (!ctx.site) throw std::runtime_error("--config is required");
  return ctx.site->site;
}

}  // namespace

void addFlags(Flags&) {}

AlarmNode::AlarmNode(NodeContext& ctx)
    : ctx_(ctx),
      alarms_pub_(ctx.participant, bus::Topic::Alarms),
      steps_(siteOf(ctx).max_clock_ahead_s()),
      // A camera's writer holds it while it reports; three status periods
      // of silence (a crash) free it for its restarted node.
      camera_reports_(siteOf(ctx), siteOf(ctx).max_clock_ahead_s(), 3 * siteOf(ctx).status_period_s()) {
  auto made = alarm::Engine::create(ctx.site->site, alarm::kTrackedInput);
  if (!made.ok()) throw std::runtime_error("alarm rules: " + made.error().str());
  engine_ = std::make_unique<alarm::Engine>(std::move(*made));
  alarm::SinkEnvironment env;
  env.log = [](const msg::Alarm& a, const std::string& line) {
    if (a.state() == msg::CLEARED) spdlog::info("ALARM {}", line);
    else spdlog::warn("ALARM {}", line);
  };
  const config::LoadedSite* site = &*ctx.site;
  env.resolve_path = [site](const std::string& p) { return site->resolve(p).string(); };
  env.problem = [](const std::string& line) { spdlog::warn("sinks: {}", line); };
  env.data_dir = ctx.site->site.data_dir().empty() ? std::filesystem::current_path()
                                                   : ctx.site->resolve(ctx.site->site.data_dir());
  auto sinks = alarm::SinkSet::create(ctx.site->site.sinks(), env);
  for (const auto& w : sinks.warnings) spdlog::warn("{}: {}", ctx.site->file.string(), w);
  if (!sinks.ok()) {
    std::string all;
    for (const auto& e : sinks.errors) all += "\n  " + e;
    throw std::runtime_error("alarm sinks:" + all);
  }
  sinks_ = std::move(sinks.sinks);

  // What was active before a restart (SIGKILL included): reconciled by the
  // engine's first steps; a batch a crash left unsent goes out first.
  // One file per deployment partition and node id: two alarm nodes (or two
  // tests) sharing a data_dir never read each other's.
  std::string state_name = ctx.participant.options().partition;
  state_name += (state_name.empty() ? "" : "-") + ctx.node_id + ".state";
  for (char& ch : state_name)
    if (ch == '/') ch = '_';
  state_path_ = env.data_dir / "alarm_state" / state_name;
  alarm::LoadedAlarmState loaded = alarm::loadAlarmState(state_path_);
  for (const auto& p : loaded.problems) spdlog::error("alarm state: {}", p);
  std::vector<alarm::Alarm> restored;
  for (const msg::Alarm& m : loaded.state.active()) {
    announced_[m.alarm_id()] = m;
    restored.push_back(fromMessage(m));
  }
  restored_ = restored.size();
  for (const auto& note : engine_->restore(std::move(restored))) spdlog::warn("alarm state: {}", note);
  if (loaded.found)
    spdlog::info("alarm state {}: {} active alarm(s) to reconcile, {} unsent message(s) to send again",
                 state_path_.string(), restored_, loaded.state.unsent_size());
  if (loaded.state.unsent_size() > 0) {
    Batch b;
    b.alarms.assign(loaded.state.unsent().begin(), loaded.state.unsent().end());
    b.wants.resize(b.alarms.size());
    b.stamp_ns = wallNs();
    out_queue_.push_back(std::move(b));
  }

  for (const auto& r : ctx.site->site.rules())
    if (r.snapshot()) snapshot_rules_.insert(r.id());
  if (!snapshot_rules_.empty()) {
    std::vector<std::string> problems;
    config::Site site_copy = ctx.site->site;
    for (auto& cam : *site_copy.mutable_cameras()) {  // calibration files relative to the site file
      if (cam.calibration().has_opencv_yaml())
        cam.mutable_calibration()->set_opencv_yaml(ctx.site->resolve(cam.calibration().opencv_yaml()).string());
    }
    cutter_ = std::make_unique<alarm::SnapshotCutter>(alarm::SnapshotCutter::create(site_copy, {}, &problems));
    for (const auto& p : problems) spdlog::warn("snapshots: {}", p);
    frames_ = std::make_unique<alarm::FrameStore>(cutter_->cameras(), ctx.site->site.max_clock_ahead_s());
    if (frames_->cameras().empty()) {
      spdlog::warn("snapshots: no camera of the site has a calibration; alarms go without snapshots");
    } else {
      // Only the channels of the cameras kept cross the bus to us.
      const std::set<std::string>& kept = frames_->cameras();
      frames_sub_ = std::make_unique<bus::Subscriber<msg::Frame>>(
          ctx.participant, bus::Topic::Frames,
          [this](bus::Sample<msg::Frame>&& s) {
            if (!frames_->wants(s.msg.camera_id())) return;
            const std::string why = frames_->put(std::make_shared<const msg::Frame>(std::move(s.msg)), wallNs());
            if (!why.empty()) bus::reportMalformed(bus::spec(bus::Topic::Frames).name, s.info.key, frames_->refusedAhead(), why);
          },
          64, bus::Channels::of(std::vector<std::string>(kept.begin(), kept.end())));
      // Each camera's shape, the clock and the writer holding its channel
      // (FrameGate): a rogue's frames neither pin memory nor take a snapshot.
      frame_gate_ = std::make_shared<FrameGate>(*ctx.site, std::vector<std::string>(kept.begin(), kept.end()));
      frames_sub_->setWriterCheck([gate = frame_gate_](const msg::Frame& f, std::string_view key, std::uint64_t writer) {
        return gate->admit(f, key, writer, wallNs(), steadyNs());
      });
    }
  }
  status_sub_ = std::make_unique<bus::Subscriber<msg::NodeStatus>>(
      ctx.participant, bus::Topic::Status, [this](bus::Sample<msg::NodeStatus>&& s) { onStatus(std::move(s)); });
  targets_sub_ = std::make_unique<bus::Subscriber<msg::Targets3D>>(
      ctx.participant, bus::Topic::Targets3D, [this](bus::Sample<msg::Targets3D>&& s) { onTargets(std::move(s)); });
  spdlog::info("{} rule(s), {} sink(s), snapshots from {} camera(s)", engine_->ruleCount(), sinks_->size(),
               frames_ ? frames_->cameras().size() : 0);
  output_ = std::thread([this] { runOutput(); });
}

AlarmNode::~AlarmNode() { stop(); }

void AlarmNode::start() {
  ticker_ = std::thread([this] { runTicker(); });
}

void AlarmNode::stop() {
  stop_ = true;
  if (ticker_.joinable()) ticker_.join();
  targets_sub_.reset();
  status_sub_.reset();
  {
    std::lock_guard lock(out_mutex_);
    out_stop_ = true;  // the output thread sends what is queued, then ends
  }
  out_cv_.notify_all();
  if (output_.joinable()) output_.join();
  frames_sub_.reset();
  if (sinks_) sinks_->waitIdle(std::chrono::milliseconds(500));
}

void AlarmNode::onStatus(bus::Sample<msg::NodeStatus>&& s) {
  // Camera health's input: a camera node's own reports (intake.hpp says
  // when a camera counts as seen and what is refused).
  alarm::CameraStatus c;
  c.key = s.info.key;
  c.writer = s.info.writer;
  c.node_id = s.msg.node_id();
  c.role = s.msg.role();
  c.camera_id = s.msg.camera_id();
  c.running = s.msg.state() == msg::RUNNING;
  c.stopping = s.msg.state() == msg::STOPPING;
  const auto& m = s.msg.metrics();
  if (const auto fps = m.find("fps"); fps != m.end()) c.fps = fps->second;
  if (const auto frames = m.find("frames"); frames != m.end()) c.frames = frames->second;
  c.time_ns = s.msg.time_ns();
  std::string why;
  std::uint64_t refused = 0;
  {
    std::lock_guard lock(mutex_);
    camera_reports_.take(c, wallNs(), &why);
    if (!why.empty()) refused = alarm::total(camera_reports_.refusals());
  }
  if (!why.empty()) bus::reportMalformed(bus::spec(bus::Topic::Status).name, s.info.key, refused, why);
}

alarm::StepContext AlarmNode::context(std::int64_t time_ns) {
  alarm::StepContext c;
  c.utc_offset_s = utcOffsetSeconds(time_ns);
  std::lock_guard lock(mutex_);
  c.cameras = camera_reports_.seen();
  return c;
}

// On the step's thread: only what the snapshot needs is noted (no frame).
void AlarmNode::emit(std::vector<msg::Alarm> alarms, std::int64_t stamp_ns) {
  if (alarms.empty()) return;
  Batch b;
  b.stamp_ns = stamp_ns;
  b.wants.resize(alarms.size());
  if (frames_ && !frames_->cameras().empty()) {
    std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < alarms.size(); ++i) {
      const msg::Alarm& a = alarms[i];
      if (a.state() != msg::RAISED || a.target_ids_size() == 0 || !snapshot_rules_.count(a.rule_id())) continue;
      alarm::SnapshotTarget t;
      t.position = {a.where().x(), a.where().y(), a.where().z()};
      const auto h = heights_.find(a.target_ids(0));
      t.height_m = h != heights_.end() ? h->second : 0;
      t.cameras.assign(a.evidence().cameras().begin(), a.evidence().cameras().end());
      t.time_ns = a.time_ns();
      b.wants[i] = std::move(t);
    }
  }
  b.alarms = std::move(alarms);
  {
    std::lock_guard lock(out_mutex_);
    out_queue_.push_back(std::move(b));
  }
  out_cv_.notify_one();
}

// The output thread: snapshots, then the bus and the sinks, in step order.
void AlarmNode::runOutput() {
  for (;;) {
    Batch b;
    std::size_t backlog = 0;
    {
      std::unique_lock lock(out_mutex_);
      // With clears not yet disposed, wake now and then to dispose them.
      while (!out_stop_ && out_queue_.empty()) {
        if (to_dispose_.empty()) {
          out_cv_.wait(lock);
        } else if (out_cv_.wait_for(lock, std::chrono::milliseconds(250)) == std::cv_status::timeout) {
          lock.unlock();
          disposeCleared(false);
          lock.lock();
        }
      }
      if (out_queue_.empty()) {  // stopping, everything sent
        lock.unlock();
        disposeCleared(true);
        return;
      }
      b = std::move(out_queue_.front());
      out_queue_.pop_front();
      backlog = out_queue_.size();
    }
    disposeCleared(false);  // what the last batch cleared may be acknowledged by now
    std::uint64_t cut = 0, missing = 0, skipped = 0;
    for (std::size_t i = 0; i < b.alarms.size(); ++i) {
      msg::Alarm& a = b.alarms[i];
      if (!b.wants[i]) continue;         // only a RAISED carries a snapshot: it travels once
      if (backlog > kSnapshotBacklog) {  // falling behind: alarms first
        ++skipped;
        continue;
      }
      if (auto s = cutter_->cut(*b.wants[i], *frames_)) {
        msg::Evidence& e = *a.mutable_evidence();
        e.set_snapshot_camera(s->camera_id);
        e.set_snapshot_jpeg(std::move(s->jpeg));
        ++cut;
      } else {
        ++missing;
      }
    }
    // Write-ahead: the state after this batch, with the batch as unsent;
    // then the bus and the sinks; then the state again, all sent.
    for (const auto& a : b.alarms) {
      if (a.state() == msg::CLEARED) {
        announced_.erase(a.alarm_id());
        continue;
      }
      msg::Alarm& kept = announced_[a.alarm_id()];
      kept = a;
      kept.mutable_evidence()->clear_snapshot_jpeg();
    }
    const Nanos ahead_from = steadyNs();
    saveState(b.alarms);
    {
      std::lock_guard lock(mutex_);
      write_ahead_ms_.add(toMs(steadyNs() - ahead_from));
    }
    // One burst: a step that raises or updates many alarms at once (a crowd
    // in a zone) sends them in a few datagrams instead of one each.
    alarms_pub_.publishMany(b.alarms, [](const msg::Alarm& a) -> const std::string& { return a.alarm_id(); },
                            b.stamp_ns);
    sinks_->publish(b.alarms);
    saveState({});
    for (const auto& a : b.alarms)
      if (a.state() == msg::CLEARED) to_dispose_.emplace_back(a.alarm_id(), steadyNs());
    disposeCleared(false);
    std::lock_guard lock(mutex_);
    latency_ms_.add(toMs(wallNs() - b.stamp_ns));
    snapshots_ += cut;
    snapshots_missing_ += missing;
    snapshots_skipped_ += skipped;
    for (const auto& a : b.alarms) {
      if (a.state() == msg::RAISED) ++raised_;
      if (a.state() == msg::CLEARED) ++cleared_;
    }
  }
}

void AlarmNode::saveState(const std::vector<msg::Alarm>& unsent) {
  msg::AlarmNodeState state;
  for (const auto& [id, a] : announced_) *state.add_active() = a;
  for (const auto& a : unsent) *state.add_unsent() = a;
  state.set_written_ns(wallNs());
  std::string why = announced_.empty() && unsent.empty() ? alarm::removeAlarmState(state_path_)
                                                         : alarm::saveAlarmState(state_path_, state);
  std::lock_guard lock(mutex_);
  if (why.empty()) {
    if (!state_error_.empty()) spdlog::info("alarm state {}: written again", state_path_.string());
    state_error_.clear();
    return;
  }
  // Logged when it starts failing (and its reason changes), not at every batch.
  if (why != state_error_) spdlog::error("alarm state: {}; a restart would not know the active alarms", why);
  ++state_errors_;
  state_error_ = std::move(why);
}

void AlarmNode::disposeCleared(bool stopping) {
  if (to_dispose_.empty()) return;
  // Every matched reader acknowledged what was written (the clears among
  // it): dispose them all. Else only those waiting longer than
  // kDisposeAfterS (a reader that slow gets the dispose without the clear).
  // Asked without waiting (0 ms) while running: the output thread asks
  // again before its next batch and every 250 ms while idle, so a slow
  // acknowledgement (Cyclone DDS to Fast DDS: 0.2 s) never delays an alarm.
  const bool acked = alarms_pub_.flush(std::chrono::milliseconds(stopping ? 300 : 0));
  const std::int64_t now = steadyNs();
  std::uint64_t n = 0;
  while (!to_dispose_.empty() &&
         (acked || now - to_dispose_.front().second >= fromSeconds(kDisposeAfterS))) {
    alarms_pub_.dispose(to_dispose_.front().first);
    to_dispose_.pop_front();
    ++n;
  }
  std::lock_guard lock(mutex_);
  disposed_ += n;
}

void AlarmNode::onTargets(bus::Sample<msg::Targets3D>&& s) {
  const alarm::StepContext ctx = context(s.msg.time_ns());
  const Nanos t0 = steadyNs();
  std::vector<alarm::Alarm> alarms;
  {
    std::lock_guard lock(engine_mutex_);
    const Nanos now = wallNs();
    if (std::string why = steps_.admit(s.msg.time_ns(), now); !why.empty()) {
      bus::reportMalformed(bus::spec(bus::Topic::Targets3D).name, s.info.key, alarm::total(steps_.refusals()), why);
      return;
    }
    alarms = engine_->step(targetsFrom(s.msg), s.msg.time_ns(), ctx);
    last_step_wall_ns_ = now;
  }
  const Nanos t1 = steadyNs();
  if (frames_) {
    std::lock_guard lock(mutex_);
    heights_.clear();
    for (const auto& t : s.msg.targets()) heights_[t.global_id()] = t.height_m();
  }
  emit(toMessages(alarms), s.msg.time_ns());
  std::lock_guard lock(mutex_);
  step_ms_.add(toMs(t1 - t0));
  step_rate_.tick(t1);
}

// Camera health and schedules must be evaluated even when fusion is silent
// (no Targets3D): once a second, tick the engine on the step clock advanced
// by the wall time since the last step.
void AlarmNode::runTicker() {
  while (!ctx_.shutdown.waitFor(std::chrono::seconds(1)) && !stop_) {
    std::vector<alarm::Alarm> alarms;
    std::int64_t t = 0;
    {
      std::lock_guard lock(engine_mutex_);
      if (wallNs() - last_step_wall_ns_ < kNsPerSecond / 2) continue;  // steps are flowing
      const Nanos last = steps_.lastStep();
      t = last ? last + (wallNs() - last_step_wall_ns_) : wallNs();
      alarms = engine_->tick(t, context(t));
    }
    emit(toMessages(alarms), t);
  }
}

void AlarmNode::fillStatus(msg::NodeStatus& status) {
  const Nanos now = steadyNs();
  const auto ts = targets_sub_ ? targets_sub_->stats() : bus::SubscriberStats{};
  std::size_t active = 0;
  alarm::Refusals step_refusals;
  std::uint64_t foreign = 0;
  {
    // Lock order: engine_mutex_ before mutex_ (as in runTicker), never nested the other way.
    std::lock_guard engine_lock(engine_mutex_);
    active = engine_->activeAlarms().size();
    step_refusals = steps_.refusals();
    foreign = engine_->foreignCameras();
  }
  std::lock_guard lock(mutex_);
  const double hz = step_rate_.rate(now);
  auto& m = *status.mutable_metrics();
  // Every refusal by its reason (intake.hpp), and in its topic's malformed count.
  auto count = [&m](const alarm::Refusals& r) {
    for (const auto& [reason, k] : r) m["refused." + reason] = static_cast<double>(k);
    return alarm::total(r);
  };
  bus::SubscriberStats targets_stats = ts;
  targets_stats.malformed += count(step_refusals);
  addTopicCounters(status, bus::Topic::Targets3D, targets_stats, hz);
  if (status_sub_) {
    bus::SubscriberStats status_stats = status_sub_->stats();
    status_stats.malformed += count(camera_reports_.refusals());
    addTopicCounters(status, bus::Topic::Status, status_stats, 0);
  }
  if (frames_sub_) {
    bus::SubscriberStats frame_stats = frames_sub_->stats();
    const std::uint64_t ahead = frames_->refusedAhead();
    m["refused.frames_ahead"] = static_cast<double>(ahead);
    frame_gate_->addMetrics(m);  // counted in malformed by the subscriber
    frame_stats.malformed += ahead;
    addTopicCounters(status, bus::Topic::Frames, frame_stats, 0);
  }
  m["foreign_cameras"] = static_cast<double>(foreign);
  addTopicCounters(status, bus::Topic::Alarms, alarms_pub_.published(), 0);
  status.set_latency_p50_ms(latency_ms_.percentile(50));
  status.set_latency_p99_ms(latency_ms_.percentile(99));
  m["steps_hz"] = hz;
  m["step_p50_ms"] = step_ms_.percentile(50);
  m["step_p99_ms"] = step_ms_.percentile(99);
  // The state file written (fdatasync'd) before each batch of alarms goes
  // out: what durability adds to capture -> alarm.
  m["write_ahead_p50_ms"] = write_ahead_ms_.percentile(50);
  m["write_ahead_p99_ms"] = write_ahead_ms_.percentile(99);
  m["alarms_raised"] = static_cast<double>(raised_);
  m["alarms_cleared"] = static_cast<double>(cleared_);
  m["alarms_active"] = static_cast<double>(active);
  m["alarms_restored"] = static_cast<double>(restored_);  // active in the state file at start
  m["alarms_disposed"] = static_cast<double>(disposed_);  // instances taken off the bus after their clear
  m["state_errors"] = static_cast<double>(state_errors_);
  if (frames_) {
    m["snapshots"] = static_cast<double>(snapshots_);
    m["snapshots_missing"] = static_cast<double>(snapshots_missing_);  // no recent frame showed the target
    m["snapshots_skipped"] = static_cast<double>(snapshots_skipped_);  // output behind: sent without
  }
  std::string failing, waiting;
  for (const auto& c : sinks_->counters()) {
    const std::string k = "sink." + c.id + ".";
    m[k + "sent"] = static_cast<double>(c.sent);
    m[k + "failed"] = static_cast<double>(c.failed);
    m[k + "dropped"] = static_cast<double>(c.dropped);
    m[k + "expired"] = static_cast<double>(c.expired);
    m[k + "corrupt"] = static_cast<double>(c.corrupt);
    m[k + "retries"] = static_cast<double>(c.retries);
    m[k + "pending"] = static_cast<double>(c.queue_depth);
    m[k + "outbox_bytes"] = static_cast<double>(c.outbox_bytes);
    m[k + "replayed"] = static_cast<double>(c.replayed);
    if (c.failed + c.dropped + c.expired + c.corrupt > 0) failing += (failing.empty() ? "" : ", ") + c.id;
    if (c.retrying)
      waiting += (waiting.empty() ? "" : ", ") + c.id + " (" + std::to_string(c.queue_depth) + " waiting)";
  }
  if (!failing.empty() || !waiting.empty() || !state_error_.empty()) {
    status.set_state(msg::DEGRADED);
    std::string detail;
    if (!failing.empty()) detail = "sink(s) failing or dropping: " + failing;
    if (!waiting.empty()) detail += (detail.empty() ? "" : "; ") + std::string("sink(s) unreachable: ") + waiting;
    if (!state_error_.empty()) detail += (detail.empty() ? "" : "; ") + state_error_;
    status.set_detail(detail);
  }
  step_ms_.reset();
  latency_ms_.reset();
  write_ahead_ms_.reset();
}

}  // namespace panoptes::alarm_node
