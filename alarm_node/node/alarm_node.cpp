#include "alarm_node.hpp"

#include <ctime>

#include <spdlog/spdlog.h>

namespace panoptes::alarm_node {

namespace {

int utcOffsetSeconds(std::int64_t wall_ns) {
  const std::time_t t = static_cast<std::time_t>(wall_ns / kNsPerSecond);
  std::tm local{};
  localtime_r(&t, &local);
  return static_cast<int>(local.tm_gmtoff);
}

}  // namespace

void addFlags(Flags&) {}

AlarmNode::AlarmNode(NodeContext& ctx) : ctx_(ctx), alarms_pub_(ctx.participant, bus::Topic::Alarms) {
  if (!ctx.site) throw std::runtime_error("--config is required");
  auto made = alarm::Engine::create(ctx.site->site);
  if (!made.ok()) {
    std::string all;
    for (const auto& e : made.errors) all += "\n  " + e.str();
    throw std::runtime_error("alarm rules:" + all);
  }
  engine_ = std::move(made.engine);
  alarm::SinkEnvironment env;
  env.log = [](const msg::Alarm& a, const std::string& line) {
    if (a.state() == msg::CLEARED) spdlog::info("ALARM {}", line);
    else spdlog::warn("ALARM {}", line);
  };
  const config::LoadedSite* site = &*ctx.site;
  env.resolve_path = [site](const std::string& p) { return site->resolve(p).string(); };
  auto sinks = alarm::SinkSet::create(ctx.site->site.sinks(), env);
  if (!sinks.ok()) {
    std::string all;
    for (const auto& e : sinks.errors) all += "\n  " + e;
    throw std::runtime_error("alarm sinks:" + all);
  }
  sinks_ = std::move(sinks.sinks);
  status_sub_ = std::make_unique<bus::Subscriber<msg::NodeStatus>>(
      ctx.participant, bus::Topic::Status, [this](bus::Sample<msg::NodeStatus>&& s) { onStatus(std::move(s)); });
  targets_sub_ = std::make_unique<bus::Subscriber<msg::Targets3D>>(
      ctx.participant, bus::Topic::Targets3D, [this](bus::Sample<msg::Targets3D>&& s) { onTargets(std::move(s)); });
  spdlog::info("{} rule(s), {} sink(s)", engine_->ruleCount(), sinks_->size());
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
  if (sinks_) sinks_->waitIdle(std::chrono::milliseconds(500));
}

void AlarmNode::onStatus(bus::Sample<msg::NodeStatus>&& s) {
  // A camera is seen while its camera node says it delivers frames.
  if (s.msg.role() != "camera" || s.msg.camera_id().empty() || s.msg.state() != msg::RUNNING) return;
  std::lock_guard lock(mutex_);
  auto& t = camera_seen_[s.msg.camera_id()];
  t = std::max(t, s.msg.time_ns());
}

alarm::StepContext AlarmNode::context(std::int64_t time_ns) {
  alarm::StepContext c;
  c.utc_offset_s = utcOffsetSeconds(time_ns);
  std::lock_guard lock(mutex_);
  for (const auto& [id, t] : camera_seen_) c.cameras.push_back({id, t});
  return c;
}

void AlarmNode::emit(const std::vector<msg::Alarm>& alarms, std::int64_t stamp_ns) {
  for (const auto& a : alarms) alarms_pub_.publish(a, a.alarm_id(), stamp_ns);
  sinks_->publish(alarms);
  std::lock_guard lock(mutex_);
  if (!alarms.empty()) latency_ms_.add(toMs(wallNs() - stamp_ns));
  for (const auto& a : alarms) {
    if (a.state() == msg::RAISED) ++raised_;
    if (a.state() == msg::CLEARED) ++cleared_;
  }
}

void AlarmNode::onTargets(bus::Sample<msg::Targets3D>&& s) {
  const alarm::StepContext ctx = context(s.msg.time_ns());
  const Nanos t0 = steadyNs();
  std::vector<msg::Alarm> alarms;
  {
    std::lock_guard lock(engine_mutex_);
    alarms = engine_->step(alarm::targetsFrom(s.msg), s.msg.time_ns(), ctx);
    last_step_ns_ = s.msg.time_ns();
    last_step_wall_ns_ = wallNs();
  }
  const Nanos t1 = steadyNs();
  emit(alarms, s.msg.time_ns());
  std::lock_guard lock(mutex_);
  step_ms_.add(toMs(t1 - t0));
  step_rate_.tick(t1);
}

// Camera health and schedules must be evaluated even when fusion is silent
// (no Targets3D): once a second, tick the engine on the step clock advanced
// by the wall time since the last step.
void AlarmNode::runTicker() {
  while (!ctx_.shutdown.waitFor(std::chrono::seconds(1)) && !stop_) {
    std::vector<msg::Alarm> alarms;
    std::int64_t t = 0;
    {
      std::lock_guard lock(engine_mutex_);
      if (wallNs() - last_step_wall_ns_ < kNsPerSecond / 2) continue;  // steps are flowing
      t = last_step_ns_ ? last_step_ns_ + (wallNs() - last_step_wall_ns_) : wallNs();
      alarms = engine_->tick(t, context(t));
    }
    emit(alarms, t);
  }
}

void AlarmNode::fillStatus(msg::NodeStatus& status) {
  const Nanos now = steadyNs();
  const auto ts = targets_sub_ ? targets_sub_->stats() : bus::SubscriberStats{};
  std::size_t active = 0;
  {
    // Lock order: engine_mutex_ before mutex_ (as in runTicker), never nested the other way.
    std::lock_guard engine_lock(engine_mutex_);
    active = engine_->activeAlarms().size();
  }
  std::lock_guard lock(mutex_);
  const double hz = step_rate_.rate(now);
  addTopicCounters(status, bus::Topic::Targets3D, ts, hz);
  addTopicCounters(status, bus::Topic::Alarms, alarms_pub_.published(), 0);
  status.set_latency_p50_ms(latency_ms_.percentile(50));
  status.set_latency_p99_ms(latency_ms_.percentile(99));
  auto& m = *status.mutable_metrics();
  m["steps_hz"] = hz;
  m["step_p50_ms"] = step_ms_.percentile(50);
  m["step_p99_ms"] = step_ms_.percentile(99);
  m["alarms_raised"] = static_cast<double>(raised_);
  m["alarms_cleared"] = static_cast<double>(cleared_);
  m["alarms_active"] = static_cast<double>(active);
  std::string failing;
  for (const auto& c : sinks_->counters()) {
    m["sink." + c.id + ".sent"] = static_cast<double>(c.sent);
    m["sink." + c.id + ".failed"] = static_cast<double>(c.failed);
    m["sink." + c.id + ".dropped"] = static_cast<double>(c.dropped);
    if (c.failed + c.dropped > 0) failing += (failing.empty() ? "" : ", ") + c.id;
  }
  if (!failing.empty()) {
    status.set_state(msg::DEGRADED);
    status.set_detail("sink(s) failing or dropping: " + failing);
  }
  step_ms_.reset();
  latency_ms_.reset();
}

}  // namespace panoptes::alarm_node
