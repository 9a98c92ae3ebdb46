#include "fusion_node.hpp"

#include <spdlog/spdlog.h>

namespace panoptes::fusion_node {

using namespace std::chrono_literals;

namespace {

fusion::Fusion makeFusion(const NodeContext& ctx, const config::FusionConfig& cfg) {
  if (!ctx.site) throw std::runtime_error("--config is required");
  std::vector<geometry::CameraModel> cameras;
  for (const auto& cam : ctx.site->site.cameras()) {
    if (!cam.enabled()) continue;
    auto model = geometry::CameraModel::fromCalibration(cam.id(), cam.calibration(), ctx.site->dir);
    if (!model) throw std::runtime_error("camera '" + cam.id() + "' calibration: " + model.error().str());
    cameras.push_back(std::move(*model));
  }
  auto made = fusion::Fusion::create(cfg, std::move(cameras));
  if (!made) throw std::runtime_error("fusion settings: " + made.error().str());
  return std::move(made).value();
}

double stepRate(const NodeContext& ctx, const config::FusionConfig& cfg) {
  if (cfg.has_rate_hz()) return cfg.rate_hz();
  // Default: the fastest camera's rate where the config says it, else 15 Hz.
  double fps = 0;
  for (const auto& c : ctx.site->site.cameras()) {
    if (c.has_synthetic() && c.synthetic().has_fps()) fps = std::max(fps, c.synthetic().fps());
    if (c.has_folder()) fps = std::max(fps, c.folder().fps());
  }
  return fps > 0 ? fps : 15.0;
}

fusion::CameraTracks toCore(const msg::Tracks2D& m) {
  fusion::CameraTracks c;
  c.camera_id = m.camera_id();
  c.frame_seq = m.frame_seq();
  c.capture_time_ns = m.capture_time_ns();
  c.tracks.reserve(static_cast<std::size_t>(m.tracks_size()));
  for (const auto& t : m.tracks()) {
    if (t.state() == msg::DELETED) continue;
    fusion::Track2D x;
    x.id = t.id();
    x.box = cv::Rect2d(t.box().x(), t.box().y(), t.box().w(), t.box().h());
    x.foot = cv::Point2d(t.foot().x(), t.foot().y());
    x.velocity = cv::Point2d(t.velocity().x(), t.velocity().y());
    x.state = static_cast<fusion::TrackState>(t.state());
    x.score = t.score();
    x.appearance.upper.assign(t.appearance().upper().begin(), t.appearance().upper().end());
    x.appearance.lower.assign(t.appearance().lower().begin(), t.appearance().lower().end());
    x.appearance.weight = t.appearance().weight();
    c.tracks.push_back(std::move(x));
  }
  return c;
}

}  // namespace

void addFlags(Flags&) {}

FusionNode::FusionNode(NodeContext& ctx)
    : ctx_(ctx),
      config_(ctx.site ? ctx.site->site.fusion() : config::FusionConfig()),
      fusion_(makeFusion(ctx, config_)),
      targets_pub_(ctx.participant, bus::Topic::Targets3D),
      clock_(stepRate(ctx, config_), config_.latency_budget_s(), config_.camera_timeout_s(),
             ctx.site->site.max_clock_ahead_s()),
      max_clock_ahead_s_(ctx.site->site.max_clock_ahead_s()) {
  for (const auto& cam : ctx.site->site.cameras())
    if (cam.enabled()) known_.insert(cam.id());
  tracks_sub_ = std::make_unique<bus::Subscriber<msg::Tracks2D>>(
      ctx.participant, bus::Topic::Tracks2D, [this](bus::Sample<msg::Tracks2D>&& s) { onTracks(std::move(s)); });
}

FusionNode::~FusionNode() { stop(); }

void FusionNode::onTracks(bus::Sample<msg::Tracks2D>&& s) {
  const Nanos now = wallNs();
  // A camera's tracks are keyed by its id: a payload naming another camera
  // lies about where it comes from. A capture time further ahead of our
  // clock than hosts' clocks may disagree would move the step clock (and
  // the core, whose steps only go forward) into the future and stall
  // fusion: refused for every camera, the site's or not (the step clock
  // checks the site's, the core keeps every camera's latest tracks).
  std::string why;
  std::uint64_t n = 0;
  {
    std::lock_guard lock(mutex_);
    if (s.msg.camera_id() != s.info.key) {
      why = "tracks of camera '" + s.msg.camera_id() + "' under the key of '" + s.info.key + "'";
      n = ++refused_key_;
    } else if (known_.count(s.msg.camera_id())) {
      // Only the site's cameras pace the steps; the core counts the others.
      why = clock_.observe(s.msg.camera_id(), s.msg.capture_time_ns(), now);
      if (!why.empty()) n = ++refused_ahead_;
    } else if (why = aheadOf(s.msg.capture_time_ns(), now, max_clock_ahead_s_, "capture time"); !why.empty()) {
      n = ++refused_ahead_;
    }
    if (why.empty()) pending_.push_back(toCore(s.msg));
  }
  if (!why.empty()) {
    bus::reportMalformed(bus::spec(bus::Topic::Tracks2D).name, s.info.key, n, why);
    return;
  }
  wake_.notify_one();
}

void FusionNode::start() {
  thread_ = std::thread([this] { run(); });
}

void FusionNode::stop() {
  stop_ = true;
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  tracks_sub_.reset();
}

void FusionNode::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    wake_.wait_for(lock, 20ms);
    if (stop_) break;
    const auto t = clock_.due(wallNs());
    if (!t) continue;
    fusion::Observations batch;
    batch.swap(pending_);
    lock.unlock();
    const Nanos t0 = steadyNs();
    const fusion::Targets out = fusion_.fuse(batch, *t);
    const Nanos t1 = steadyNs();
    publish(out);
    lock.lock();
    step_rate_.tick(t1);
    step_ms_.add(toMs(t1 - t0));
    if (out.oldest_capture_ns) latency_ms_.add(toMs(wallNs() - out.time_ns));
    targets_ = 0;
    for (const auto& x : out.targets)
      if (x.state != fusion::TargetState::kDeleted && x.state != fusion::TargetState::kTentative) ++targets_;
    timing_ = out.cameras;
  }
}

void FusionNode::publish(const fusion::Targets& t) {
  msg::Targets3D m;
  m.set_time_ns(t.time_ns);
  m.set_step(t.step);
  m.set_oldest_capture_ns(t.oldest_capture_ns);
  for (const auto& x : t.targets) {
    auto* o = m.add_targets();
    o->set_global_id(x.global_id);
    o->mutable_position()->set_x(x.position.x);
    o->mutable_position()->set_y(x.position.y);
    o->mutable_position()->set_z(x.position.z);
    o->mutable_velocity()->set_x(x.velocity.x);
    o->mutable_velocity()->set_y(x.velocity.y);
    o->mutable_velocity()->set_z(x.velocity.z);
    for (double c : x.covariance) o->add_covariance(c);
    for (const auto& c : x.cameras) o->add_cameras(c);
    o->set_residual_px(x.residual_px);
    o->set_state(static_cast<msg::TargetState>(x.state));
    for (const auto& r : x.tracks) {
      auto* ref = o->add_tracks();
      ref->set_camera_id(r.camera_id);
      ref->set_track_id(r.track_id);
      ref->set_reprojection_error_px(r.reprojection_error_px);
    }
    o->set_height_m(x.height_m);
    o->set_first_seen_ns(x.first_seen_ns);
  }
  for (const auto& c : t.cameras) {
    auto* o = m.add_cameras();
    o->set_camera_id(c.camera_id);
    o->set_lag_ms(c.lag_ms);
    o->set_skew_ms(c.skew_ms);
    o->set_used(c.used);
  }
  targets_pub_.publish(m, "", t.time_ns);
}

void FusionNode::fillStatus(msg::NodeStatus& status) {
  const Nanos now = steadyNs();
  auto ts = tracks_sub_ ? tracks_sub_->stats() : bus::SubscriberStats{};
  std::lock_guard lock(mutex_);
  ts.malformed += refused_key_ + refused_ahead_;  // parsed, but lying about their camera or time
  const double hz = step_rate_.rate(now);
  addTopicCounters(status, bus::Topic::Tracks2D, ts, 0);
  addTopicCounters(status, bus::Topic::Targets3D, targets_pub_.published(), hz);
  status.set_latency_p50_ms(latency_ms_.percentile(50));
  status.set_latency_p99_ms(latency_ms_.percentile(99));
  auto& m = *status.mutable_metrics();
  m["steps_hz"] = hz;
  m["targets"] = static_cast<double>(targets_);
  m["step_p50_ms"] = step_ms_.percentile(50);
  m["step_p99_ms"] = step_ms_.percentile(99);
  m["late_frames"] = static_cast<double>(fusion_.lateFrames());
  m["unknown_camera_frames"] = static_cast<double>(fusion_.unknownCameraFrames());
  m["refused_tracks"] = static_cast<double>(refused_key_ + refused_ahead_);
  m["refused.tracks2d_key"] = static_cast<double>(refused_key_);
  m["refused.tracks2d_ahead"] = static_cast<double>(refused_ahead_);
  int used = 0;
  std::string missing;
  for (const auto& c : timing_) {
    m["lag_ms." + c.camera_id] = c.lag_ms;
    m["skew_ms." + c.camera_id] = c.skew_ms;
    if (c.used) ++used;
    else missing += (missing.empty() ? "" : ", ") + c.camera_id;
  }
  m["cameras_used"] = used;
  if (!missing.empty()) {
    status.set_state(msg::DEGRADED);
    status.set_detail("no recent tracks from " + missing);
  }
  step_ms_.reset();
  latency_ms_.reset();
}

}  // namespace panoptes::fusion_node
