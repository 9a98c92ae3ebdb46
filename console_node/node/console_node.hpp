#pragma once
// console_node's adapter (docs/console.md): the bus in, HTTP(S) out.
//
// Bus: status, targets3d, alarms, alarm_acks and tracks2d always; frames of
// a camera only while a viewer watches it (a camera's liveness and whether
// its picture is frozen come from its tracker's Tracks2D). Each sample goes
// into the core (SiteState, FrameStore) under one lock.
// Acknowledgements and comments written on the page are published on
// panoptes/alarm_acks; those of other consoles are published again by this
// one, so they outlive the console that wrote them.
//
// HTTP (http_server.cpp, cpp-httplib): the page, its JSON API, server-sent
// events (targets at the fusion rate, alarms on change, health every
// second and on change), camera pictures paced per viewer, /metrics,
// /healthz, /readyz; logins and sessions when the site names a password file.
#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "panoptes/alarm.pb.h"
#include "panoptes/common/frame_gate.hpp"
#include "panoptes/common/node.hpp"
#include "panoptes/console/auth.hpp"
#include "panoptes/console/frames.hpp"
#include "panoptes/console/metrics.hpp"
#include "panoptes/console/site_state.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes::console_node {

void addFlags(Flags& flags);

class HttpServer;

class ConsoleNode final : public Node {
 public:
  explicit ConsoleNode(NodeContext& ctx);
  ~ConsoleNode() override;
  void start() override;
  void stop() override;
  void fillStatus(msg::NodeStatus& status) override;

  // ---- for the HTTP side (thread-safe)
  // Runs f(SiteState&) under the state lock.
  template <class F>
  auto withState(F&& f) {
    std::lock_guard lock(state_mutex_);
    return f(*state_);
  }
  // Versions of what the event stream sends; it waits on eventsChanged().
  struct Versions {
    std::uint64_t targets = 0, alarms = 0, health = 0;
    bool operator==(const Versions&) const = default;
  };
  Versions versions();
  // Waits until versions() differs from `seen`, a stop, or `timeout`.
  Versions waitEvents(const Versions& seen, std::chrono::milliseconds timeout);
  bool stopping() const { return stopping_.load(); }

  // Writes an acknowledgement or comment; "" when done, else why not.
  std::string note(const std::string& alarm_id, msg::AlarmAckKind kind, const std::string& user,
                   const std::string& comment);
  // The camera's latest picture if it is another frame than `after` (waits
  // up to `wait` for one); nullopt when none came.
  std::optional<console::Picture> picture(const std::string& camera, std::uint64_t after, int width,
                                          std::chrono::milliseconds wait, std::string* error);
  console::Pacer& pacer() { return pacer_; }
  console::ConsoleCounters counters();
  void countJpeg(const std::string& camera);
  void countStream(int delta);
  void countLogin(bool ok);
  void countRefused();
  const std::string& nodeId() const { return ctx_.node_id; }
  bool isCamera(const std::string& id) const;

 private:
  void onStatus(bus::Sample<msg::NodeStatus>&& s);
  void onTargets(bus::Sample<msg::Targets3D>&& s);
  void onAlarm(bus::Sample<msg::Alarm>&& s);
  void onAck(bus::Sample<msg::AlarmAck>&& s);
  void onTracks(bus::Sample<msg::Tracks2D>&& s);
  void onFrame(bus::Sample<msg::Frame>&& s);
  void watch(const std::string& camera);  // frames of `camera` subscribed
  void republishAcks();                    // on the housekeeping thread
  void runHousekeeping();
  void bumpEvents();

  NodeContext& ctx_;
  console::Settings settings_;
  std::mutex state_mutex_;
  std::unique_ptr<console::SiteState> state_;
  console::FrameStore frames_;
  console::Pacer pacer_;

  std::mutex events_mutex_;
  std::condition_variable events_cv_;
  std::uint64_t health_version_ = 0;
  std::atomic<bool> stopping_{false};

  std::mutex frame_wait_mutex_;
  std::condition_variable frame_cv_;

  std::mutex counters_mutex_;
  console::ConsoleCounters counters_;
  std::uint64_t acks_written_ = 0, acks_republished_ = 0, acks_refused_ = 0;
  std::atomic<std::uint64_t> ack_seq_{0};

  bus::Publisher<msg::AlarmAck> acks_pub_;
  std::shared_ptr<FrameGate> frame_gate_;  // the frames subscribers' check
  std::mutex republish_mutex_;
  std::vector<msg::AlarmAck> republish_;   // other consoles' notes, to write again
  std::mutex feeds_mutex_;
  struct Feed {
    std::unique_ptr<bus::Subscriber<msg::Frame>> sub;
    Nanos wanted_ns = 0;  // the last time a viewer asked (steady clock)
  };
  std::map<std::string, Feed> feeds_;
  std::uint64_t frames_received_ = 0, frames_dropped_feeds_ = 0;  // under feeds_mutex_

  std::unique_ptr<HttpServer> http_;
  std::thread housekeeping_;
  // The subscribers go in stop(), while the status thread may still ask
  // for their counters (runNode's reporter lives a little longer).
  std::mutex subs_mutex_;
  std::unique_ptr<bus::Subscriber<msg::NodeStatus>> status_sub_;
  std::unique_ptr<bus::Subscriber<msg::Targets3D>> targets_sub_;
  std::unique_ptr<bus::Subscriber<msg::Alarm>> alarms_sub_;
  std::unique_ptr<bus::Subscriber<msg::AlarmAck>> acks_sub_;
  std::unique_ptr<bus::Subscriber<msg::Tracks2D>> tracks_sub_;
};

}  // namespace panoptes::console_node
