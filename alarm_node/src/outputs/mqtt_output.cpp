// MQTT with libmosquitto: one topic per rule, <topic_prefix>/<rule_id>. A
// network thread keeps the connection and reconnects with backoff; a
// delivery waits (up to timeout_s) for a connection and for the broker's
// acknowledgement of the message.
#include <mosquitto.h>
#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

#include "panoptes/alarm/sinks.hpp"

namespace panoptes::alarm {
namespace {

class MqttOutput final : public AlarmOutput {
 public:
  MqttOutput(const config::MqttSink& config, mosquitto* client) : config_(config), client_(client) {
    mosquitto_user_data_set(client_, this);
    mosquitto_connect_callback_set(client_, &MqttOutput::onConnect);
    mosquitto_disconnect_callback_set(client_, &MqttOutput::onDisconnect);
    mosquitto_publish_callback_set(client_, &MqttOutput::onPublish);
    network_ = std::thread([this] { keepConnected(); });
  }

  ~MqttOutput() override {
    cancel();
    network_.join();
    mosquitto_disconnect(client_);
    mosquitto_destroy(client_);
  }

  bool deliver(const msg::Alarm& alarm, const std::string& json) override {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(config_.timeout_s()));
    std::unique_lock lock(mutex_);
    if (!wake_.wait_until(lock, deadline, [&] { return connected_ || cancelled_; }) || cancelled_) {
      return false;
    }
    lock.unlock();
    const std::string topic = config_.topic_prefix() + "/" + alarm.rule_id();
    int mid = 0;
    const int rc = mosquitto_publish(client_, &mid, topic.c_str(), static_cast<int>(json.size()),
                                     json.data(), static_cast<int>(config_.qos()), config_.retain());
    if (rc != MOSQ_ERR_SUCCESS) return false;
    lock.lock();
    // Acknowledged (qos 1, 2) or written to the socket (qos 0).
    const bool done = wake_.wait_until(lock, deadline, [&] { return acked_.count(mid) || cancelled_; });
    const bool acked = acked_.erase(mid) > 0;
    return done && acked;
  }

  void cancel() override {
    {
      std::lock_guard lock(mutex_);
      cancelled_ = true;
    }
    wake_.notify_all();
  }

 private:
  // The network thread: connects, runs the client's loop, and reconnects
  // after a refused or lost connection with backoff (0.5 s doubling, at
  // most 10 s). libmosquitto's own loop thread gives up when the very first
  // connection is refused, hence this one.
  void keepConnected() {
    sigset_t pipe;
    sigemptyset(&pipe);
    sigaddset(&pipe, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe, nullptr);
    double backoff_s = 0.5;
    bool linked = false;  // the socket is open (CONNACK may still be due)
    while (true) {
      if (!linked) {
        linked = mosquitto_connect(client_, config_.host().c_str(),
                                   static_cast<int>(config_.port()),
                                   static_cast<int>(config_.keepalive_s())) == MOSQ_ERR_SUCCESS;
      }
      if (linked && mosquitto_loop(client_, 100, 1) == MOSQ_ERR_SUCCESS) {
        backoff_s = 0.5;
        std::lock_guard lock(mutex_);
        if (cancelled_) return;
        continue;
      }
      linked = false;
      {
        std::lock_guard lock(mutex_);
        connected_ = false;
      }
      std::unique_lock lock(mutex_);
      if (wake_.wait_for(lock, std::chrono::duration<double>(backoff_s), [&] { return cancelled_; })) {
        return;
      }
      backoff_s = std::min(backoff_s * 2, 10.0);
    }
  }

  static void onConnect(mosquitto*, void* self, int rc) {
    auto* me = static_cast<MqttOutput*>(self);
    {
      std::lock_guard lock(me->mutex_);
      me->connected_ = rc == 0;
    }
    me->wake_.notify_all();
  }
  static void onDisconnect(mosquitto*, void* self, int) {
    auto* me = static_cast<MqttOutput*>(self);
    std::lock_guard lock(me->mutex_);
    me->connected_ = false;
  }
  static void onPublish(mosquitto*, void* self, int mid) {
    auto* me = static_cast<MqttOutput*>(self);
    {
      std::lock_guard lock(me->mutex_);
      me->acked_.insert(mid);
    }
    me->wake_.notify_all();
  }

  const config::MqttSink config_;
  mosquitto* client_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool connected_ = false;
  bool cancelled_ = false;
  std::set<int> acked_;
  std::thread network_;  // last: starts once everything above exists
};

}  // namespace

std::unique_ptr<AlarmOutput> makeMqttOutput(const config::MqttSink& config, std::string* error) {
  if (config.host().empty() || config.port() == 0 || config.port() > 65535) {
    *error = "host and port (1..65535) are required";
    return nullptr;
  }
  if (config.qos() > 2) {
    *error = "qos: must be 0, 1 or 2";
    return nullptr;
  }
  if (config.timeout_s() <= 0) {
    *error = "timeout_s: must be > 0";
    return nullptr;
  }
  static const int init = mosquitto_lib_init();
  if (init != MOSQ_ERR_SUCCESS) {
    *error = "libmosquitto initialisation failed";
    return nullptr;
  }
  mosquitto* client =
      mosquitto_new(config.client_id().empty() ? nullptr : config.client_id().c_str(), true, nullptr);
  if (!client) {
    *error = "cannot create an MQTT client";
    return nullptr;
  }
  return std::make_unique<MqttOutput>(config, client);
}

}  // namespace panoptes::alarm
