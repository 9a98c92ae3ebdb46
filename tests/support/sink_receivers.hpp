#pragma once
// Real alarm receivers on 127.0.0.1 for the tests: a mosquitto broker
// started and stopped by the test, a libmosquitto subscriber, and an HTTP
// webhook receiver (cpp-httplib) that can be taken down and brought back on
// its port. Shared by the sink tests (tests/unit/alarm/sinks_test.cpp) and
// the fault matrix (tests/e2e/fault_matrix_test.cpp).
#include <arpa/inet.h>
#include <fcntl.h>
#include <google/protobuf/util/json_util.h>
#include <httplib.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "panoptes/alarm.pb.h"

extern char** environ;

namespace panoptes::testing {

namespace sink_receivers_detail {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
}  // namespace sink_receivers_detail
using namespace sink_receivers_detail;

// A port nobody listens on (bound, read, released).
inline int freePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

constexpr const char* kMosquitto = "/usr/sbin/mosquitto";

// A broker's TLS listener and logins (all empty: plain, anonymous).
struct BrokerSecurity {
  fs::path ca, certificate, key;  // TLS with this server certificate
  fs::path password_file;         // mosquitto_passwd's; no anonymous clients
  bool require_certificate = false;
};

// A mosquitto broker on 127.0.0.1:port, started and stopped (SIGTERM) by
// the test. Persistent: it keeps its sessions in `dir` across a restart.
class Broker {
 public:
  Broker(const fs::path& dir, int port, bool persistent = false, const BrokerSecurity& sec = {}) : port_(port) {
    // Started as root, mosquitto runs as its own user: it must be able to
    // write its database here (and read its files).
    if (persistent || !sec.certificate.empty() || !sec.password_file.empty())
      fs::permissions(dir, fs::perms::all, fs::perm_options::add);
    const fs::path conf = dir / ("mosquitto_" + std::to_string(port) + ".conf");
    std::ofstream out(conf);
    out << "listener " << port << " 127.0.0.1\n"
        << "allow_anonymous " << (sec.password_file.empty() ? "true" : "false") << "\n"
        << (persistent ? "persistence true\npersistence_location " + dir.string() + "/\n"
                       : std::string("persistence false\n"));
    if (!sec.password_file.empty()) out << "password_file " << sec.password_file.string() << "\n";
    if (!sec.certificate.empty())
      out << "cafile " << sec.ca.string() << "\ncertfile " << sec.certificate.string() << "\nkeyfile "
          << sec.key.string() << "\nrequire_certificate " << (sec.require_certificate ? "true" : "false") << "\n";
    out.close();
    std::string prog = kMosquitto;
    std::string flag = "-c";
    std::string conf_s = conf.string();
    char* argv[] = {prog.data(), flag.data(), conf_s.data(), nullptr};
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, STDERR_FILENO, (dir / "mosquitto.log").c_str(),
                                     O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (posix_spawn(&pid_, kMosquitto, &files, nullptr, argv, environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&files);
  }
  ~Broker() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  // Polls a TCP connect every 20 ms for up to 5 s.
  bool waitListening() const {
    for (int i = 0; i < 250 && pid_ > 0; ++i) {
      const int fd = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in addr{};
      addr.sin_family = AF_INET;
      addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      addr.sin_port = htons(static_cast<std::uint16_t>(port_));
      const bool ok = connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
      close(fd);
      if (ok) return true;
      std::this_thread::sleep_for(milliseconds(20));
    }
    return false;
  }

 private:
  int port_;
  pid_t pid_ = -1;
};

// A libmosquitto subscriber that collects (topic, payload). With a client
// id, a persistent session (QoS 1): across a broker restart it reconnects
// (libmosquitto's loop thread) and gets what was published meanwhile.
// A subscriber's TLS and login, for a secured broker (all empty: none).
struct SubscriberLogin {
  std::string ca, certificate, key, username, password;
};

class MqttSubscriber {
 public:
  MqttSubscriber(int port, const std::string& pattern, const std::string& client_id = "",
                 const SubscriberLogin& login = {}) {
    mosquitto_lib_init();
    client_ = mosquitto_new(client_id.empty() ? nullptr : client_id.c_str(), client_id.empty(), this);
    if (!login.username.empty()) mosquitto_username_pw_set(client_, login.username.c_str(), login.password.c_str());
    if (!login.ca.empty())
      mosquitto_tls_set(client_, login.ca.c_str(), nullptr, login.certificate.empty() ? nullptr : login.certificate.c_str(),
                        login.key.empty() ? nullptr : login.key.c_str(), nullptr);
    mosquitto_reconnect_delay_set(client_, 1, 1, false);
    mosquitto_message_callback_set(client_, [](mosquitto*, void* self, const mosquitto_message* m) {
      auto* me = static_cast<MqttSubscriber*>(self);
      std::lock_guard lock(me->mutex_);
      me->messages_.emplace_back(m->topic,
                                 std::string(static_cast<const char*>(m->payload),
                                             static_cast<std::size_t>(m->payloadlen)));
      me->cv_.notify_all();
    });
    mosquitto_subscribe_callback_set(client_, [](mosquitto*, void* self, int, int, const int*) {
      auto* me = static_cast<MqttSubscriber*>(self);
      std::lock_guard lock(me->mutex_);
      me->subscribed_ = true;
      me->cv_.notify_all();
    });
    connected_ = mosquitto_connect(client_, "127.0.0.1", port, 30) == MOSQ_ERR_SUCCESS &&
                 mosquitto_subscribe(client_, nullptr, pattern.c_str(), 1) == MOSQ_ERR_SUCCESS &&
                 mosquitto_loop_start(client_) == MOSQ_ERR_SUCCESS;
  }
  ~MqttSubscriber() {
    mosquitto_disconnect(client_);
    mosquitto_loop_stop(client_, false);
    mosquitto_destroy(client_);
  }
  bool waitSubscribed() {
    std::unique_lock lock(mutex_);
    return connected_ && cv_.wait_for(lock, std::chrono::seconds(5), [&] { return subscribed_; });
  }
  // Every (topic, payload) so far.
  std::vector<std::pair<std::string, std::string>> messages() const {
    std::lock_guard lock(mutex_);
    return messages_;
  }
  std::vector<std::pair<std::string, std::string>> waitFor(std::size_t n, int seconds = 5) {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, std::chrono::seconds(seconds), [&] { return messages_.size() >= n; });
    return messages_;
  }
  // The messages of topics under `prefix` whose payload is an alarm, waiting
  // up to `seconds` for those of `ids` to have come.
  std::vector<msg::Alarm> alarmsFor(const std::string& prefix, const std::set<std::string>& ids, int seconds) {
    const auto until = Clock::now() + std::chrono::seconds(seconds);
    for (;;) {
      std::vector<msg::Alarm> out;
      std::set<std::string> seen;
      {
        std::lock_guard lock(mutex_);
        for (const auto& [topic, payload] : messages_) {
          msg::Alarm a;
          if (topic.rfind(prefix, 0) != 0 || !google::protobuf::util::JsonStringToMessage(payload, &a).ok()) continue;
          seen.insert(a.alarm_id());
          out.push_back(a);
        }
      }
      if (std::includes(seen.begin(), seen.end(), ids.begin(), ids.end()) || Clock::now() > until) return out;
      std::this_thread::sleep_for(milliseconds(20));
    }
  }

 private:
  mosquitto* client_ = nullptr;
  bool connected_ = false;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool subscribed_ = false;
  std::vector<std::pair<std::string, std::string>> messages_;
};

// An HTTP receiver of webhook POSTs on 127.0.0.1:port (a free one unless
// given): each request's body and headers, answered 200. down() stops it
// (connections are refused); up() brings it back on the same port. With a
// certificate and key, HTTPS (and with a client CA, clients must present
// a certificate it signed).
class WebhookReceiver {
 public:
  struct Request {
    std::string body, idempotency_key;
    std::string authorization, timestamp, signature;
    bool client_certificate = false;  // the client presented one (HTTPS)
  };
  struct Tls {
    std::string certificate, key, client_ca;
  };
  explicit WebhookReceiver(int port = 0, Tls tls = {}) : port_(port > 0 ? port : freePort()), tls_(std::move(tls)) {}
  ~WebhookReceiver() { down(); }
  std::string url() const {
    return (tls_.certificate.empty() ? "http" : "https") + std::string("://127.0.0.1:") + std::to_string(port_) + "/alarms";
  }
  int port() const { return port_; }
  bool up() {
    if (server_) return true;
    if (tls_.certificate.empty()) {
      server_ = std::make_unique<httplib::Server>();
    } else {
      server_ = std::make_unique<httplib::SSLServer>(tls_.certificate.c_str(), tls_.key.c_str(),
                                                     tls_.client_ca.empty() ? nullptr : tls_.client_ca.c_str());
      if (!server_->is_valid()) {
        server_.reset();
        return false;
      }
    }
    server_->Post("/alarms", [this](const httplib::Request& req, httplib::Response& res) {
      X509* peer = req.ssl ? SSL_get1_peer_certificate(req.ssl) : nullptr;
      const bool client_certificate = peer != nullptr;
      X509_free(peer);
      std::lock_guard lock(mutex_);
      requests_.push_back({req.body, req.get_header_value("Idempotency-Key"), req.get_header_value("Authorization"),
                           req.get_header_value("X-Panoptes-Timestamp"), req.get_header_value("X-Panoptes-Signature"),
                           client_certificate});
      res.status = 200;
    });
    // SO_REUSEADDR (httplib's default): the port can be taken again at once.
    if (!server_->bind_to_port("127.0.0.1", port_)) {
      server_.reset();
      return false;
    }
    thread_ = std::thread([this] { server_->listen_after_bind(); });
    for (int i = 0; i < 100 && !server_->is_running(); ++i) std::this_thread::sleep_for(milliseconds(20));
    return server_->is_running();
  }
  void down() {
    if (!server_) return;
    server_->stop();
    thread_.join();
    server_.reset();
  }
  std::vector<Request> requests() const {
    std::lock_guard lock(mutex_);
    return requests_;
  }

 private:
  int port_;
  Tls tls_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<Request> requests_;
};

}  // namespace panoptes::testing
