#include "console_node.hpp"

#include <spdlog/spdlog.h>

#include "http_server.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::console_node {

namespace {

constexpr Nanos kFeedIdle = 10 * kNsPerSecond;          // unwatched this long: frames unsubscribed
constexpr auto kHousekeepingPeriod = std::chrono::milliseconds(250);
constexpr auto kHealthEvery = std::chrono::seconds(1);

// A file the site names, read whole; the error names the field and the file.
std::string readNamed(const config::LoadedSite& site, const std::string& field, const std::string& path) {
  config::Diagnostics d;
  const auto resolved = site.resolve(path);
  const auto text = config::readFile(resolved, &d);
  if (!text) throw std::runtime_error("console." + field + ": cannot read '" + resolved.string() + "'");
  return *text;
}

HttpSettings httpSettings(const NodeContext& ctx) {
  const config::LoadedSite& site = *ctx.site;
  const auto& k = site.site.console();
  HttpSettings h;
  h.address = k.listen_address();
  h.port = static_cast<int>(k.port());
  if (ctx.flags.isSet("port")) {
    const auto p = ctx.flags.getInt("port", std::cerr);
    if (!p || *p < 0 || *p > 65535) throw std::invalid_argument("--port must be within 0..65535");
    h.port = static_cast<int>(*p);
  }
  if (!k.password_file().empty()) {
    const auto path = site.resolve(k.password_file()).string();
    auto users = console::Users::parse(readNamed(site, "password_file", k.password_file()), path);
    if (!users) throw std::runtime_error("console.password_file: " + users.error().str());
    h.users = std::move(*users);
  }
  // checkSite refuses this already; the console does not rely on it.
  if (!h.users && !config::isLoopbackAddress(h.address))
    throw std::runtime_error("console.listen_address '" + h.address +
                             "' is not loopback and no console.password_file is set: refusing to listen");
  if (!k.token_file().empty()) {
    const auto path = site.resolve(k.token_file()).string();
    auto token = console::parseToken(readNamed(site, "token_file", k.token_file()), path);
    if (!token) throw std::runtime_error("console.token_file: " + token.error().str());
    h.token = std::move(*token);
  }
  if (!k.tls_certificate_file().empty()) {
    h.tls_certificate = site.resolve(k.tls_certificate_file()).string();
    h.tls_key = site.resolve(k.tls_key_file()).string();
    (void)readNamed(site, "tls_certificate_file", k.tls_certificate_file());
    (void)readNamed(site, "tls_key_file", k.tls_key_file());
  }
  h.session_lifetime = fromSeconds(k.session_lifetime_s());
  h.max_viewers = k.max_viewers();
  return h;
}

}  // namespace

void addFlags(Flags& flags) {
  flags.option("port", "PORT", "listen on this TCP port instead of the site's console.port (0: any free port)");
}

ConsoleNode::ConsoleNode(NodeContext& ctx)
    : ctx_(ctx),
      settings_(console::settingsFrom(ctx.site->site)),
      frames_(settings_.jpeg_quality),
      pacer_(settings_.jpeg_max_fps),
      acks_pub_(ctx.participant, bus::Topic::AlarmAcks),
      frame_gate_(std::make_shared<FrameGate>(*ctx.site, settings_.cameras)) {
  std::vector<std::string> problems;
  console::SiteMap map = console::siteMap(ctx.site->site, ctx.site->dir, &problems);
  for (const auto& p : problems) spdlog::warn("map: {}", p);
  map.set_console_id(ctx.node_id);
  map.set_jpeg_max_fps(settings_.jpeg_max_fps);
  state_ = std::make_unique<console::SiteState>(std::move(map), settings_, wallNs());
  // The server binds here, so that a port in use stops the node at once.
  http_ = std::make_unique<HttpServer>(*this, httpSettings(ctx));

  status_sub_ = std::make_unique<bus::Subscriber<msg::NodeStatus>>(
      ctx.participant, bus::Topic::Status, [this](bus::Sample<msg::NodeStatus>&& s) { onStatus(std::move(s)); });
  alarms_sub_ = std::make_unique<bus::Subscriber<msg::Alarm>>(
      ctx.participant, bus::Topic::Alarms, [this](bus::Sample<msg::Alarm>&& s) { onAlarm(std::move(s)); });
  acks_sub_ = std::make_unique<bus::Subscriber<msg::AlarmAck>>(
      ctx.participant, bus::Topic::AlarmAcks, [this](bus::Sample<msg::AlarmAck>&& s) { onAck(std::move(s)); });
  tracks_sub_ = std::make_unique<bus::Subscriber<msg::Tracks2D>>(
      ctx.participant, bus::Topic::Tracks2D, [this](bus::Sample<msg::Tracks2D>&& s) { onTracks(std::move(s)); });
  targets_sub_ = std::make_unique<bus::Subscriber<msg::Targets3D>>(
      ctx.participant, bus::Topic::Targets3D, [this](bus::Sample<msg::Targets3D>&& s) { onTargets(std::move(s)); });
  spdlog::info("console for site '{}': {} camera(s), {}{}", ctx.site->site.name(), settings_.cameras.size(),
               ctx.site->site.console().password_file().empty() ? "no login (loopback only)" : "login required",
               settings_.frozen_check ? ", frozen cameras told by their trackers" : "");
}

ConsoleNode::~ConsoleNode() { stop(); }

void ConsoleNode::start() {
  http_->start();
  spdlog::info("listening on {}", http_->url());
  housekeeping_ = std::thread([this] { runHousekeeping(); });
}

void ConsoleNode::stop() {
  if (stopping_.exchange(true)) return;
  events_cv_.notify_all();
  frame_cv_.notify_all();
  if (http_) http_->stop();
  if (housekeeping_.joinable()) housekeeping_.join();
  {
    std::lock_guard lock(subs_mutex_);
    targets_sub_.reset();
    tracks_sub_.reset();
    acks_sub_.reset();
    alarms_sub_.reset();
    status_sub_.reset();
  }
  std::map<std::string, Feed> feeds;
  {
    std::lock_guard lock(feeds_mutex_);
    feeds.swap(feeds_);
  }
  feeds.clear();
  acks_pub_.flush(std::chrono::milliseconds(300));
}

// ---------------------------------------------------------------- bus in

void ConsoleNode::onStatus(bus::Sample<msg::NodeStatus>&& s) {
  std::string why;
  std::uint64_t refused = 0;
  {
    std::lock_guard lock(state_mutex_);
    why = state_->onStatus(s.msg, s.info.key, wallNs());
    if (!why.empty())
      for (const auto& [reason, n] : state_->refusals()) refused += n;
  }
  if (!why.empty()) bus::reportMalformed(bus::spec(bus::Topic::Status).name, s.info.key, refused, why);
}

void ConsoleNode::onTargets(bus::Sample<msg::Targets3D>&& s) {
  {
    std::lock_guard lock(state_mutex_);
    state_->onTargets(s.msg, wallNs());
  }
  bumpEvents();
}

void ConsoleNode::onAlarm(bus::Sample<msg::Alarm>&& s) {
  {
    std::lock_guard lock(state_mutex_);
    state_->onAlarm(s.msg, wallNs());
  }
  bumpEvents();
}

void ConsoleNode::onAck(bus::Sample<msg::AlarmAck>&& s) {
  bool fresh = false;
  {
    std::lock_guard lock(state_mutex_);
    const std::string why = console::SiteState::checkAck(s.msg);
    if (!why.empty()) {
      spdlog::warn("alarm ack '{}' refused: {}", s.msg.ack_id(), why);
      std::lock_guard c(counters_mutex_);
      ++acks_refused_;
      return;
    }
    fresh = state_->onAck(s.msg);
  }
  if (!fresh) return;
  bumpEvents();
  // Another console's note: kept in this console's writer too, so a console
  // started after that one has gone still sees it (transient-local). Not
  // written from here: a write from a reader's callback on its own topic
  // waits for that very reader (both vendors deliver to local readers in
  // the write); the housekeeping thread writes it.
  if (s.msg.console_id() != ctx_.node_id) {
    std::lock_guard lock(republish_mutex_);
    republish_.push_back(std::move(s.msg));
  }
}

void ConsoleNode::republishAcks() {
  std::vector<msg::AlarmAck> todo;
  {
    std::lock_guard lock(republish_mutex_);
    todo.swap(republish_);
  }
  for (const auto& a : todo) acks_pub_.publish(a, a.ack_id(), a.time_ns());
  std::lock_guard c(counters_mutex_);
  acks_republished_ += todo.size();
}

void ConsoleNode::onTracks(bus::Sample<msg::Tracks2D>&& s) {
  frames_.putTracks(s.msg);
  std::lock_guard lock(state_mutex_);
  state_->onTracks(s.msg, wallNs());
}

void ConsoleNode::onFrame(bus::Sample<msg::Frame>&& s) {
  const Nanos now = wallNs();
  {
    std::lock_guard lock(state_mutex_);
    state_->onFrame(s.msg.camera_id(), s.msg.seq(), s.msg.capture_time_ns(), s.msg.width(), s.msg.height(), now);
  }
  {
    std::lock_guard lock(feeds_mutex_);
    ++frames_received_;
  }
  frames_.put(std::make_shared<const msg::Frame>(std::move(s.msg)), now);
  frame_cv_.notify_all();
}

bool ConsoleNode::isCamera(const std::string& id) const {
  return std::find(settings_.cameras.begin(), settings_.cameras.end(), id) != settings_.cameras.end();
}

void ConsoleNode::watch(const std::string& camera) {
  std::lock_guard lock(feeds_mutex_);
  Feed& f = feeds_[camera];
  f.wanted_ns = steadyNs();
  if (f.sub) return;
  f.sub = std::make_unique<bus::Subscriber<msg::Frame>>(
      ctx_.participant, bus::Topic::Frames, [this](bus::Sample<msg::Frame>&& s) { onFrame(std::move(s)); }, 2,
      bus::Channels::one(camera));
  // The camera, its shape, the clock, the writer holding its channel:
  // refused before the queue, counted as refused.frames_* (FrameGate).
  f.sub->setWriterCheck([gate = frame_gate_](const msg::Frame& m, std::string_view key, std::uint64_t writer) {
    return gate->admit(m, key, writer, wallNs(), steadyNs());
  });
  spdlog::debug("frames of {} subscribed", camera);
}

// ---------------------------------------------------------------- events

void ConsoleNode::bumpEvents() { events_cv_.notify_all(); }

ConsoleNode::Versions ConsoleNode::versions() {
  Versions v;
  {
    std::lock_guard lock(state_mutex_);
    v.targets = state_->targetsVersion();
    v.alarms = state_->alarmsVersion();
  }
  std::lock_guard lock(events_mutex_);
  v.health = health_version_;
  return v;
}

ConsoleNode::Versions ConsoleNode::waitEvents(const Versions& seen, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  Versions v = versions();
  while (v == seen && !stopping_ && std::chrono::steady_clock::now() < deadline) {
    std::unique_lock lock(events_mutex_);
    // Woken by every sample that changes something (bumpEvents) and by the
    // housekeeping thread; a short wait bounds a missed wake-up.
    events_cv_.wait_for(lock, std::chrono::milliseconds(100));
    lock.unlock();
    v = versions();
  }
  return v;
}

void ConsoleNode::runHousekeeping() {
  std::vector<console::CameraHealth> last;
  auto last_health = std::chrono::steady_clock::now();
  while (!stopping_) {
    {
      std::unique_lock lock(events_mutex_);
      events_cv_.wait_for(lock, kHousekeepingPeriod, [this] { return stopping_.load(); });
    }
    if (stopping_) break;
    const Nanos now = wallNs();
    std::vector<console::CameraHealth> health;
    {
      std::lock_guard lock(state_mutex_);
      const console::Health h = state_->health(now);
      for (const auto& c : h.cameras()) health.push_back(c.health());
    }
    // Health goes out every second, and at once when a camera's changes.
    const auto t = std::chrono::steady_clock::now();
    if (health != last || t - last_health >= kHealthEvery) {
      for (std::size_t i = 0; i < health.size() && i < last.size(); ++i)
        if (health[i] != last[i])
          spdlog::info("camera {}: {}", settings_.cameras[i], console::CameraHealth_Name(health[i]));
      last = health;
      last_health = t;
      {
        std::lock_guard lock(events_mutex_);
        ++health_version_;
      }
      events_cv_.notify_all();
    }
    republishAcks();
    pacer_.prune(now, 60 * kNsPerSecond);
    {  // frames only while someone watches
      std::vector<std::unique_ptr<bus::Subscriber<msg::Frame>>> gone;
      std::vector<std::string> forget;
      {
        std::lock_guard lock(feeds_mutex_);
        for (auto it = feeds_.begin(); it != feeds_.end();) {
          if (steadyNs() - it->second.wanted_ns > kFeedIdle) {
            gone.push_back(std::move(it->second.sub));
            forget.push_back(it->first);
            it = feeds_.erase(it);
          } else {
            ++it;
          }
        }
      }
      gone.clear();  // outside the lock: a reader's destructor waits for its callbacks
      for (const auto& cam : forget) {
        frames_.forget(cam);
        spdlog::debug("frames of {} unsubscribed (nobody watches)", cam);
      }
    }
  }
}

// ---------------------------------------------------------------- for HTTP

std::string ConsoleNode::note(const std::string& alarm_id, msg::AlarmAckKind kind, const std::string& user,
                              const std::string& comment) {
  msg::AlarmAck a;
  const Nanos now = wallNs();
  a.set_ack_id(ctx_.node_id + "-" + std::to_string(now) + "-" + std::to_string(++ack_seq_));
  a.set_alarm_id(alarm_id);
  a.set_kind(kind);
  a.set_user(user);
  a.set_comment(comment);
  a.set_time_ns(now);
  a.set_console_id(ctx_.node_id);
  {
    std::lock_guard lock(state_mutex_);
    if (!state_->alarm(alarm_id)) return "no alarm '" + alarm_id + "'";
    const std::string why = console::SiteState::checkAck(a);
    if (!why.empty()) return why;
    state_->onAck(a);  // shown at once; our own sample coming back is known
  }
  bumpEvents();
  if (!acks_pub_.publish(a, a.ack_id(), now)) return "the bus refused the note";
  spdlog::info("alarm {} {} by {}", alarm_id, kind == msg::ACKNOWLEDGE ? "acknowledged" : "commented", user);
  std::lock_guard c(counters_mutex_);
  ++acks_written_;
  return {};
}

std::optional<console::Picture> ConsoleNode::picture(const std::string& camera, std::uint64_t after, int width,
                                                     std::chrono::milliseconds wait, std::string* error) {
  watch(camera);
  {
    std::unique_lock lock(frame_wait_mutex_);
    // Another frame than the viewer has (a restarted camera counts from 1 again).
    frame_cv_.wait_for(lock, wait, [&] {
      const std::uint64_t seq = frames_.latestSeq(camera);
      return stopping_ || (seq != 0 && seq != after);
    });
  }
  const std::uint64_t seq = frames_.latestSeq(camera);
  if (seq == 0 || seq == after) return std::nullopt;
  return frames_.picture(camera, width, error);
}

console::ConsoleCounters ConsoleNode::counters() {
  console::ConsoleCounters c;
  {
    std::lock_guard lock(counters_mutex_);
    c = counters_;
  }
  std::lock_guard lock(feeds_mutex_);
  c.frames_received = frames_received_;
  return c;
}

void ConsoleNode::countJpeg(const std::string& camera) {
  std::lock_guard lock(counters_mutex_);
  ++counters_.jpegs_sent[camera];
}

void ConsoleNode::countStream(int delta) {
  std::lock_guard lock(counters_mutex_);
  counters_.event_streams = static_cast<std::uint64_t>(static_cast<std::int64_t>(counters_.event_streams) + delta);
}

void ConsoleNode::countLogin(bool ok) {
  std::lock_guard lock(counters_mutex_);
  ++(ok ? counters_.logins_ok : counters_.logins_failed);
}

void ConsoleNode::countRefused() {
  std::lock_guard lock(counters_mutex_);
  ++counters_.requests_refused;
}

void ConsoleNode::fillStatus(msg::NodeStatus& status) {
  const Nanos now = wallNs();
  bool ready = false;
  std::map<std::string, std::uint64_t> refusals;
  std::uint64_t refused = 0;
  {
    std::lock_guard lock(state_mutex_);
    ready = state_->ready(now);
    refusals = state_->refusals();
  }
  for (const auto& [reason, n] : refusals) refused += n;
  status.set_state(msg::RUNNING);
  status.set_detail(http_->url() + (ready ? "" : " (not every expected node seen)"));
  {
    std::lock_guard lock(subs_mutex_);
    auto add = [&](bus::Topic topic, const auto& sub, std::uint64_t more_malformed = 0) {
      if (!sub) return;
      bus::SubscriberStats st = sub->stats();
      st.malformed += more_malformed;
      addTopicCounters(status, topic, st, 0);
    };
    add(bus::Topic::Status, status_sub_, refused);  // statuses refused by the site state
    add(bus::Topic::Targets3D, targets_sub_);
    add(bus::Topic::Alarms, alarms_sub_);
    add(bus::Topic::AlarmAcks, acks_sub_);
    add(bus::Topic::Tracks2D, tracks_sub_);
  }
  addTopicCounters(status, bus::Topic::AlarmAcks, acks_pub_.published(), 0);
  const console::ConsoleCounters c = counters();
  auto& m = *status.mutable_metrics();
  std::uint64_t jpegs = 0;
  for (const auto& [cam, n] : c.jpegs_sent) jpegs += n;
  m["event_streams"] = static_cast<double>(c.event_streams);
  m["jpegs_sent"] = static_cast<double>(jpegs);
  m["jpegs_encoded"] = static_cast<double>(frames_.encoded());
  m["frames_received"] = static_cast<double>(c.frames_received);
  m["sessions"] = static_cast<double>(http_->sessions());
  m["logins_failed"] = static_cast<double>(c.logins_failed);
  m["requests_refused"] = static_cast<double>(c.requests_refused);
  m["ready"] = ready ? 1 : 0;
  for (const auto& [reason, n] : refusals) m["refused." + reason] = static_cast<double>(n);
  frame_gate_->addMetrics(m);
  std::lock_guard lock(counters_mutex_);
  m["acks_written"] = static_cast<double>(acks_written_);
  m["acks_republished"] = static_cast<double>(acks_republished_);
  m["acks_refused"] = static_cast<double>(acks_refused_);
}

}  // namespace panoptes::console_node
