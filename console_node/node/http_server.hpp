#pragma once
// The console's HTTP(S) server over cpp-httplib (Debian's libcpp-httplib):
// routes, access (logins, sessions, the scrapers' token, CSRF, Host check),
// server-sent events, camera pictures. docs/console.md lists the endpoints.
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "panoptes/console/auth.hpp"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace panoptes::console_node {

class ConsoleNode;

struct HttpSettings {
  std::string address = "127.0.0.1";
  int port = 8080;                          // 0: any free port
  std::string tls_certificate, tls_key;     // both or neither (resolved paths)
  std::optional<console::Users> users;      // none: no login (loopback only)
  std::optional<std::string> token;         // scrapers' bearer token
  Nanos session_lifetime = 12 * 3600 * kNsPerSecond;
  std::size_t max_viewers = 16;
};

class HttpServer {
 public:
  // Binds the socket; throws std::runtime_error naming the address or the
  // TLS files when it cannot.
  HttpServer(ConsoleNode& node, HttpSettings settings);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  void start();  // serves on its own thread
  void stop();   // returns when every request has ended
  std::string url() const;  // "http://127.0.0.1:8080/"
  bool tls() const { return !settings_.tls_certificate.empty(); }
  std::size_t sessions();

 private:
  struct Access {
    bool ok = false;
    std::string user;   // "" without login
    std::string csrf;
    std::string viewer; // who to pace pictures for
  };
  Access access(const httplib::Request& req);
  bool hostAllowed(const httplib::Request& req) const;
  void routes();
  void refuse(const httplib::Request& req, httplib::Response& res, int status, const std::string& why);

  ConsoleNode& node_;
  HttpSettings settings_;
  std::unique_ptr<httplib::Server> server_;
  int bound_port_ = 0;
  std::mutex auth_mutex_;
  console::Sessions sessions_;
  console::LoginThrottle throttle_;
  std::string open_csrf_;     // without login: one CSRF token for the console
  std::atomic<std::size_t> streams_{0};
  std::thread thread_;
};

// A random token of `bytes` bytes, hex (OpenSSL's RAND_bytes). Throws when
// the generator fails.
std::string randomToken(std::size_t bytes = 32);

}  // namespace panoptes::console_node
