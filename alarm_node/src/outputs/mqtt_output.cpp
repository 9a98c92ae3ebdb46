// MQTT with libmosquitto: one topic per rule, <topic_prefix>/<rule_id>. A
// network thread keeps the connection and reconnects with backoff; a
// delivery waits (up to timeout_s) for a connection and for the broker's
// acknowledgement of the message, else it is tried again from the outbox.
// A persistent session (clean_session false, a fixed client id) and a
// retained status: "online" once connected, "offline" as the last will
// and at a clean stop. TLS to the broker (its certificate verified, its
// name against `host`) and a login whose password comes from a file.
#include <mosquitto.h>
#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "panoptes/alarm/sinks.hpp"
#include "panoptes/common/config.hpp"

namespace panoptes::alarm {
namespace {

class MqttOutput final : public AlarmOutput {
 public:
  MqttOutput(const config::MqttSink& config, mosquitto* client, std::function<void(const std::string&)> problem)
      : config_(config),
        client_(client),
        problem_(std::move(problem)),
        status_topic_(config.status_topic().empty() ? config.topic_prefix() + "/status" : config.status_topic()) {
    mosquitto_user_data_set(client_, this);
    mosquitto_will_set(client_, status_topic_.c_str(), 7, "offline", 1, true);
    mosquitto_connect_callback_set(client_, &MqttOutput::onConnect);
    mosquitto_disconnect_callback_set(client_, &MqttOutput::onDisconnect);
    mosquitto_publish_callback_set(client_, &MqttOutput::onPublish);
    network_ = std::thread([this] { keepConnected(); });
  }

  ~MqttOutput() override {
    cancel();
    network_.join();
    // A clean stop: "offline" (retained) before the disconnect, which the
    // broker does not answer with the will. Up to 0.5 s.
    bool connected = false;
    {
      std::lock_guard lock(mutex_);
      connected = connected_;
    }
    int mid = 0;
    if (connected && mosquitto_publish(client_, &mid, status_topic_.c_str(), 7, "offline", 1, true) ==
                         MOSQ_ERR_SUCCESS) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
      while (std::chrono::steady_clock::now() < until && mosquitto_loop(client_, 50, 1) == MOSQ_ERR_SUCCESS) {
        std::lock_guard lock(mutex_);
        if (acked_.count(mid)) break;
      }
    }
    mosquitto_disconnect(client_);
    mosquitto_loop(client_, 50, 1);
    mosquitto_destroy(client_);
  }

  Delivery deliver(const msg::Alarm& alarm, const std::string& json) override {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(config_.timeout_s()));
    std::unique_lock lock(mutex_);
    if (!wake_.wait_until(lock, deadline, [&] { return connected_ || cancelled_; }) || cancelled_) {
      return Delivery::Retry;
    }
    lock.unlock();
    const std::string topic = config_.topic_prefix() + "/" + alarm.rule_id();
    int mid = 0;
    const int rc = mosquitto_publish(client_, &mid, topic.c_str(), static_cast<int>(json.size()),
                                     json.data(), static_cast<int>(config_.qos()), config_.retain());
    // A topic or payload the broker can never take; anything else (no
    // connection, out of memory) may pass later.
    if (rc == MOSQ_ERR_PAYLOAD_SIZE || rc == MOSQ_ERR_INVAL || rc == MOSQ_ERR_MALFORMED_UTF8) {
      return Delivery::Rejected;
    }
    if (rc != MOSQ_ERR_SUCCESS) return Delivery::Retry;
    lock.lock();
    // Acknowledged (qos 1, 2) or written to the socket (qos 0).
    wake_.wait_until(lock, deadline, [&] { return acked_.count(mid) || cancelled_; });
    const bool acked = acked_.count(mid) > 0;
    // One delivery at a time: any other acknowledgement is of an attempt
    // given up on (its message resent by libmosquitto after a reconnect).
    acked_.clear();
    return acked ? Delivery::Sent : Delivery::Retry;
  }

  void onReady(std::function<void()> ready) override {
    std::lock_guard lock(mutex_);
    ready_ = std::move(ready);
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

  static void onConnect(mosquitto* client, void* self, int rc) {
    auto* me = static_cast<MqttOutput*>(self);
    if (rc == 0) mosquitto_publish(client, nullptr, me->status_topic_.c_str(), 6, "online", 1, true);
    // A refusal (bad login, not authorised) once per kind, not per retry.
    if (rc != 0 && rc != me->refused_ && me->problem_)
      me->problem_("mqtt " + me->config_.host() + ":" + std::to_string(me->config_.port()) +
                   ": the broker refused the connection: " + mosquitto_connack_string(rc));
    me->refused_ = rc;
    std::function<void()> ready;
    {
      std::lock_guard lock(me->mutex_);
      me->connected_ = rc == 0;
      if (rc == 0) ready = me->ready_;
    }
    me->wake_.notify_all();
    if (ready) ready();  // the sink's worker: try now, not after its backoff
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
  const std::function<void(const std::string&)> problem_;
  int refused_ = 0;  // the network thread's: the last CONNACK refusal told
  const std::string status_topic_;
  std::function<void()> ready_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool connected_ = false;
  bool cancelled_ = false;
  std::set<int> acked_;
  std::thread network_;  // last: starts once everything above exists
};

}  // namespace

std::unique_ptr<AlarmOutput> makeMqttOutput(const config::MqttSink& config, std::string* error,
                                            std::vector<std::string>* warnings,
                                            std::function<void(const std::string&)> problem) {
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
  if (config.username().empty() != config.password_file().empty()) {
    *error = config.username().empty() ? "password_file: needs a username" : "username: needs a password_file";
    return nullptr;
  }
  const config::TlsClient& tls = config.tls();
  if (tls.certificate_file().empty() != tls.key_file().empty()) {
    *error = "tls: give both certificate_file and key_file, or neither";
    return nullptr;
  }
  std::string password;
  if (!config.password_file().empty()) {
    std::string why, warning;
    auto secret = config::readSecretFile(config.password_file(), &why, &warning);
    if (!secret) {
      *error = "password_file: " + why;
      return nullptr;
    }
    if (!warning.empty() && warnings) warnings->push_back("password_file: " + warning);
    password = std::move(*secret);
  }
  static const int init = mosquitto_lib_init();
  if (init != MOSQ_ERR_SUCCESS) {
    *error = "libmosquitto initialisation failed";
    return nullptr;
  }
  if (!config.clean_session() && config.client_id().empty()) {
    *error = "client_id: a persistent session (clean_session: false) needs a client id";
    return nullptr;
  }
  mosquitto* client = mosquitto_new(config.client_id().empty() ? nullptr : config.client_id().c_str(),
                                    config.clean_session(), nullptr);
  if (!client) {
    *error = "cannot create an MQTT client";
    return nullptr;
  }
  auto fail = [&](std::string why) {
    mosquitto_destroy(client);
    *error = std::move(why);
    return nullptr;
  };
  if (!password.empty() &&
      mosquitto_username_pw_set(client, config.username().c_str(), password.c_str()) != MOSQ_ERR_SUCCESS)
    return fail("username: cannot be used (not UTF-8?)");
  if (config.has_tls()) {
    // Verified against ca_file, else the system's CAs; TLS 1.2 at least.
    const char* ca_file = tls.ca_file().empty() ? nullptr : tls.ca_file().c_str();
    const char* ca_path = ca_file ? nullptr : "/etc/ssl/certs";
    const int rc = mosquitto_tls_set(client, ca_file, ca_path,
                                     tls.certificate_file().empty() ? nullptr : tls.certificate_file().c_str(),
                                     tls.key_file().empty() ? nullptr : tls.key_file().c_str(), nullptr);
    if (rc != MOSQ_ERR_SUCCESS)
      return fail("tls: cannot use ca_file '" + tls.ca_file() + "', certificate_file '" + tls.certificate_file() +
                  "' or key_file '" + tls.key_file() + "' (" + mosquitto_strerror(rc) + ")");
    if (mosquitto_tls_opts_set(client, 1 /* SSL_VERIFY_PEER */, "tlsv1.2", nullptr) != MOSQ_ERR_SUCCESS)
      return fail("tls: TLS 1.2 is not available");
  }
  return std::make_unique<MqttOutput>(config, client, std::move(problem));
}

}  // namespace panoptes::alarm
