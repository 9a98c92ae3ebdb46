#include "http_server.hpp"

#include <httplib.h>
#include <openssl/rand.h>
#include <sys/socket.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>

#include "console_node.hpp"
#include "panoptes/console/json.hpp"
#include "panoptes/console/metrics.hpp"
#include "web_files.hpp"

namespace panoptes::console_node {

namespace {

constexpr const char* kCookie = "panoptes_session";
constexpr const char* kCsrfHeader = "X-Panoptes-Csrf";
constexpr std::size_t kMaxBody = 64 * 1024;             // bytes: logins and notes are small
constexpr auto kStreamKeepAlive = std::chrono::seconds(15);
constexpr auto kPictureWait = std::chrono::milliseconds(2000);
constexpr int kMaxPictureWidth = 1920;

const char* contentType(std::string_view path) {
  auto ends = [&](std::string_view ext) { return path.size() >= ext.size() && path.substr(path.size() - ext.size()) == ext; };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".svg")) return "image/svg+xml";
  return "application/octet-stream";
}

const WebFile* webFile(std::string_view path) {
  for (const auto& f : webFiles())
    if (f.path == path) return &f;
  return nullptr;
}

// What a page may load and talk to: this console only.
void securityHeaders(httplib::Response& res) {
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_header("X-Frame-Options", "DENY");
  res.set_header("Referrer-Policy", "no-referrer");
  res.set_header("Content-Security-Policy",
                 "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; "
                 "connect-src 'self'; frame-ancestors 'none'; form-action 'self'; base-uri 'none'");
}

void json(httplib::Response& res, const std::string& body, int status = 200) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(body, "application/json");
}

std::string errorJson(const std::string& why) {
  std::string out = "{\"error\":\"";
  for (const char c : why) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"}";
}

bool isPublic(const std::string& path) {
  return path == "/login.html" || path == "/login.js" || path == "/console.css" || path == "/favicon.svg" ||
         path == "/api/login" || path == "/healthz" || path == "/readyz";
}

std::string sseEvent(const char* name, const std::string& data) {
  return std::string("event: ") + name + "\ndata: " + data + "\n\n";
}

std::optional<std::uint64_t> parseUint(const std::string& s) {
  if (s.empty() || s.size() > 20 || !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  try {
    return std::stoull(s);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace

std::string randomToken(std::size_t bytes) {
  std::vector<std::uint8_t> buf(bytes);
  if (RAND_bytes(buf.data(), static_cast<int>(buf.size())) != 1) throw std::runtime_error("RAND_bytes failed");
  return console::toHex(buf);
}

HttpServer::HttpServer(ConsoleNode& node, HttpSettings settings)
    : node_(node),
      settings_(std::move(settings)),
      sessions_(settings_.session_lifetime),
      open_csrf_(randomToken(16)) {
  if (tls()) {
    auto ssl = std::make_unique<httplib::SSLServer>(settings_.tls_certificate.c_str(), settings_.tls_key.c_str());
    if (!ssl->is_valid())
      throw std::runtime_error("console TLS: cannot use certificate '" + settings_.tls_certificate + "' with key '" +
                               settings_.tls_key + "' (PEM files, the key matching the certificate)");
    server_ = std::move(ssl);
  } else {
    server_ = std::make_unique<httplib::Server>();
  }
  // Long requests (event streams, pictures waiting for a frame) hold a
  // thread each: room for every viewer's stream and pictures.
  const std::size_t threads = std::min<std::size_t>(128, 8 + 6 * settings_.max_viewers);
  server_->new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, with which a
  // second process could bind the same port and take half the connections.
  server_->set_socket_options([](int sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  server_->set_payload_max_length(kMaxBody);
  server_->set_read_timeout(std::chrono::seconds(10));
  server_->set_write_timeout(std::chrono::seconds(10));
  server_->set_keep_alive_timeout(5);
  routes();
  if (settings_.port == 0) {
    bound_port_ = server_->bind_to_any_port(settings_.address);
    if (bound_port_ <= 0) throw std::runtime_error("console: cannot listen on " + settings_.address + " (any port)");
  } else {
    if (!server_->bind_to_port(settings_.address, settings_.port))
      throw std::runtime_error("console: cannot listen on " + settings_.address + ":" + std::to_string(settings_.port) +
                               " (in use, or not an address of this host)");
    bound_port_ = settings_.port;
  }
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  thread_ = std::thread([this] {
    if (!server_->listen_after_bind()) spdlog::error("the console's HTTP server stopped unexpectedly");
  });
}

void HttpServer::stop() {
  if (server_) server_->stop();
  if (thread_.joinable()) thread_.join();
}

std::string HttpServer::url() const {
  const bool v6 = settings_.address.find(':') != std::string::npos;
  return std::string(tls() ? "https" : "http") + "://" + (v6 ? "[" + settings_.address + "]" : settings_.address) +
         ":" + std::to_string(bound_port_) + "/";
}

std::size_t HttpServer::sessions() {
  std::lock_guard lock(auth_mutex_);
  return sessions_.size();
}

// Without a login the console is on loopback only; a page of another site
// could still reach it through a name that resolves to 127.0.0.1 (DNS
// rebinding), so the Host header must be a loopback name.
bool HttpServer::hostAllowed(const httplib::Request& req) const {
  if (settings_.users) return true;
  std::string host = req.get_header_value("Host");
  if (host.empty()) return true;  // HTTP/1.0 tools
  if (host.front() == '[') {
    host = host.substr(1, host.find(']') == std::string::npos ? std::string::npos : host.find(']') - 1);
  } else if (const auto colon = host.rfind(':'); colon != std::string::npos) {
    host = host.substr(0, colon);
  }
  return config::isLoopbackAddress(host) || host == settings_.address;
}

HttpServer::Access HttpServer::access(const httplib::Request& req) {
  Access a;
  const std::string v = req.has_param("v") ? req.get_param_value("v").substr(0, 32) : std::string();
  if (!settings_.users) {
    a.ok = true;
    a.user = "operator";
    a.csrf = open_csrf_;
    a.viewer = "open:" + req.remote_addr + ":" + v;
    return a;
  }
  const auto token = console::cookieValue(req.get_header_value("Cookie"), kCookie);
  if (token) {
    std::lock_guard lock(auth_mutex_);
    if (auto s = sessions_.check(*token, wallNs())) {
      a.ok = true;
      a.user = s->user;
      a.csrf = s->csrf;
      a.viewer = token->substr(0, 16) + ":" + v;
      return a;
    }
  }
  return a;
}

void HttpServer::refuse(const httplib::Request& req, httplib::Response& res, int status, const std::string& why) {
  node_.countRefused();
  spdlog::debug("{} {} from {}: {} ({})", req.method, req.path, req.remote_addr, status, why);
  const bool page = req.method == "GET" && (req.path == "/" || req.path.ends_with(".html"));
  if (status == 401 && page) {
    res.status = 303;
    res.set_header("Location", "/login.html");
    return;
  }
  if (status == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"panoptes\"");
  json(res, errorJson(why), status);
}

void HttpServer::routes() {
  httplib::Server& s = *server_;

  s.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    securityHeaders(res);
    if (!hostAllowed(req)) {
      refuse(req, res, 403, "Host '" + req.get_header_value("Host") + "' is not this console's");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (isPublic(req.path)) return httplib::Server::HandlerResponse::Unhandled;
    if (req.path == "/metrics" && settings_.token) {
      const auto t = console::bearerToken(req.get_header_value("Authorization"));
      if (t && console::constantTimeEquals(*t, *settings_.token)) return httplib::Server::HandlerResponse::Unhandled;
    }
    const Access a = access(req);
    if (!a.ok) {
      refuse(req, res, 401, "log in first (POST /api/login) or send the scrapers' token");
      return httplib::Server::HandlerResponse::Handled;
    }
    // Every change comes with the session's CSRF token: a page of another
    // site can make the browser POST here but cannot read the token.
    if (req.method == "POST" && req.path != "/api/login" &&
        !console::constantTimeEquals(req.get_header_value(kCsrfHeader), a.csrf)) {
      refuse(req, res, 403, std::string("missing or wrong ") + kCsrfHeader + " header");
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  s.set_exception_handler([](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown error";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    spdlog::error("{} {}: {}", req.method, req.path, what);
    json(res, errorJson("internal error: " + what), 500);
  });
  s.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    const char* what = res.status == 404 ? "no such page" : res.status == 400 ? "bad request" : "error";
    json(res, errorJson(what), res.status);
  });

  // ---- the page
  auto serve = [](const std::string& path) {
    return [path](const httplib::Request&, httplib::Response& res) {
      const WebFile* f = webFile(path);
      if (!f) {
        json(res, errorJson("no such page"), 404);
        return;
      }
      res.set_header("Cache-Control", "no-cache");
      res.set_content(std::string(f->text), contentType(path));
    };
  };
  s.Get("/", serve("/index.html"));
  for (const auto& f : webFiles()) s.Get(std::string(f.path), serve(std::string(f.path)));

  // ---- access
  s.Post("/api/login", [this](const httplib::Request& req, httplib::Response& res) {
    if (!settings_.users) {
      json(res, "{\"user\":\"operator\",\"login\":false}");
      return;
    }
    console::LoginRequest login;
    const std::string bad = console::fromJson(req.body, &login);
    if (!bad.empty()) {
      json(res, errorJson("login: " + bad), 400);
      return;
    }
    const Nanos now = wallNs();
    {
      std::lock_guard lock(auth_mutex_);
      if (!throttle_.allowed(now)) {
        const Nanos wait = throttle_.retryAfter(now);
        res.set_header("Retry-After", std::to_string(std::max<Nanos>(1, wait / kNsPerSecond + 1)));
        json(res, errorJson("too many failed logins; try again later"), 429);
        return;
      }
    }
    const bool ok = settings_.users->verify(login.user(), login.password());
    node_.countLogin(ok);
    if (!ok) {
      {
        std::lock_guard lock(auth_mutex_);
        throttle_.failed(now);
      }
      spdlog::warn("failed login for '{}' from {}", login.user().substr(0, 64), req.remote_addr);
      json(res, errorJson("wrong user or password"), 401);
      return;
    }
    const std::string token = randomToken(32), csrf = randomToken(16);
    {
      std::lock_guard lock(auth_mutex_);
      sessions_.create(token, login.user(), csrf, now);
    }
    spdlog::info("'{}' logged in from {}", login.user(), req.remote_addr);
    std::string cookie = std::string(kCookie) + "=" + token + "; Path=/; HttpOnly; SameSite=Strict; Max-Age=" +
                         std::to_string(settings_.session_lifetime / kNsPerSecond);
    if (tls()) cookie += "; Secure";
    res.set_header("Set-Cookie", cookie);
    json(res, "{\"user\":" + std::string("\"") + login.user() + "\",\"login\":true}");
  });
  s.Post("/api/logout", [this](const httplib::Request& req, httplib::Response& res) {
    if (const auto token = console::cookieValue(req.get_header_value("Cookie"), kCookie)) {
      std::lock_guard lock(auth_mutex_);
      sessions_.remove(*token);
    }
    res.set_header("Set-Cookie", std::string(kCookie) + "=; Path=/; HttpOnly; SameSite=Strict; Max-Age=0");
    json(res, "{}");
  });

  // ---- state as JSON
  s.Get("/api/site", [this](const httplib::Request& req, httplib::Response& res) {
    const Access a = access(req);
    console::SiteMap m = node_.withState([](console::SiteState& st) { return st.map(); });
    m.set_user(a.user);
    m.set_csrf(a.csrf);
    json(res, console::toJson(m));
  });
  s.Get("/api/targets", [this](const httplib::Request&, httplib::Response& res) {
    json(res, node_.withState([](console::SiteState& st) { return console::toJson(st.targets()); }));
  });
  s.Get("/api/alarms", [this](const httplib::Request&, httplib::Response& res) {
    json(res, node_.withState([](console::SiteState& st) { return console::toJson(st.alarms()); }));
  });
  s.Get("/api/health", [this](const httplib::Request&, httplib::Response& res) {
    json(res, node_.withState([](console::SiteState& st) { return console::toJson(st.health(wallNs())); }));
  });
  s.Get(R"(/api/alarms/(.+)/snapshot\.jpg)", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    const std::string jpeg = node_.withState([&](console::SiteState& st) { return st.snapshot(id); });
    if (jpeg.empty()) {
      json(res, errorJson("alarm '" + id + "' has no snapshot"), 404);
      return;
    }
    res.set_header("Cache-Control", "private, max-age=3600");
    res.set_content(jpeg, "image/jpeg");
  });
  auto note = [this](msg::AlarmAckKind kind) {
    return [this, kind](const httplib::Request& req, httplib::Response& res) {
      const Access a = access(req);
      console::NoteRequest body;
      const std::string bad = req.body.empty() ? std::string() : console::fromJson(req.body, &body);
      if (!bad.empty()) {
        json(res, errorJson("note: " + bad), 400);
        return;
      }
      const std::string id = req.matches[1];
      const std::string why = node_.note(id, kind, a.user, body.comment());
      if (!why.empty()) {
        json(res, errorJson(why), why.rfind("no alarm", 0) == 0 ? 404 : 400);
        return;
      }
      const auto view = node_.withState([&](console::SiteState& st) { return st.alarm(id); });
      json(res, view ? console::toJson(*view) : "{}");
    };
  };
  s.Post(R"(/api/alarms/(.+)/ack)", note(msg::ACKNOWLEDGE));
  s.Post(R"(/api/alarms/(.+)/comment)", note(msg::COMMENT));

  // ---- events: targets at the fusion rate, alarms on change, health every second
  s.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
    if (streams_.load() >= settings_.max_viewers) {
      res.set_header("Retry-After", "5");
      json(res, errorJson("too many viewers (console.max_viewers)"), 503);
      return;
    }
    ++streams_;
    node_.countStream(+1);
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Accel-Buffering", "no");
    auto sent = std::make_shared<ConsoleNode::Versions>();
    auto first = std::make_shared<bool>(true);
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, sent, first](std::size_t, httplib::DataSink& sink) {
          if (node_.stopping()) return false;
          const ConsoleNode::Versions v = *first ? node_.versions() : node_.waitEvents(*sent, kStreamKeepAlive);
          if (node_.stopping()) return false;
          std::string out;
          if (*first) out += "retry: 2000\n\n";
          if (*first || v.targets != sent->targets)
            out += sseEvent("targets", node_.withState([](console::SiteState& st) {
              console::MapTargets t = st.targets();
              t.set_sent_ns(wallNs());
              return console::toJson(t);
            }));
          if (*first || v.alarms != sent->alarms)
            out += sseEvent("alarms", node_.withState([](console::SiteState& st) { return console::toJson(st.alarms()); }));
          if (*first || v.health != sent->health)
            out += sseEvent("health", node_.withState([](console::SiteState& st) { return console::toJson(st.health(wallNs())); }));
          if (out.empty()) out = ": keep-alive\n\n";
          *first = false;
          *sent = v;
          return sink.write(out.data(), out.size());
        },
        [this](bool) {
          --streams_;
          node_.countStream(-1);
        });
  });

  // ---- camera pictures: the next frame after `after`, paced per viewer
  s.Get(R"(/api/cameras/([^/]+)/frame\.jpg)", [this](const httplib::Request& req, httplib::Response& res) {
    const std::string cam = req.matches[1];
    if (!node_.isCamera(cam)) {
      json(res, errorJson("no camera '" + cam + "'"), 404);
      return;
    }
    std::uint64_t after = 0;
    int width = 0;
    if (req.has_param("after")) {
      const auto v = parseUint(req.get_param_value("after"));
      if (!v) {
        json(res, errorJson("after= takes a frame number"), 400);
        return;
      }
      after = *v;
    }
    if (req.has_param("width")) {
      const auto v = parseUint(req.get_param_value("width"));
      if (!v || *v < 16 || *v > static_cast<std::uint64_t>(kMaxPictureWidth)) {
        json(res, errorJson("width= takes 16.." + std::to_string(kMaxPictureWidth) + " pixels"), 400);
        return;
      }
      width = static_cast<int>(*v);
    }
    const Access a = access(req);
    const auto wait = node_.pacer().book(a.viewer, cam, wallNs());
    if (!wait) {
      res.set_header("Retry-After", "1");
      json(res, errorJson("one picture at a time per camera and viewer"), 429);
      return;
    }
    if (*wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(*wait));
    std::string error;
    const auto pic = node_.picture(cam, after, width, kPictureWait, &error);
    if (!pic) {
      if (!error.empty()) {
        json(res, errorJson("camera " + cam + ": " + error), 502);
        return;
      }
      res.status = 204;  // no new frame within the wait: the camera may be down
      res.set_header("Cache-Control", "no-store");
      return;
    }
    node_.countJpeg(cam);
    res.set_header("Cache-Control", "no-store");
    res.set_header("X-Frame-Seq", std::to_string(pic->seq));
    res.set_header("X-Capture-Ns", std::to_string(pic->capture_ns));
    res.set_header("X-Received-Ns", std::to_string(pic->received_ns));
    res.set_header("X-Tracks", std::to_string(pic->tracks));
    res.set_header("Access-Control-Expose-Headers", "X-Frame-Seq, X-Capture-Ns, X-Received-Ns, X-Tracks");
    res.set_content(*pic->jpeg, "image/jpeg");
  });

  // ---- monitoring
  s.Get("/metrics", [this](const httplib::Request&, httplib::Response& res) {
    const console::ConsoleCounters c = node_.counters();
    std::string text = node_.withState([&](console::SiteState& st) { return console::renderMetrics(st, c, wallNs()); });
    res.set_header("Cache-Control", "no-store");
    res.set_content(text, "text/plain; version=0.0.4; charset=utf-8");
  });
  s.Get("/healthz", [](const httplib::Request&, httplib::Response& res) { res.set_content("ok\n", "text/plain"); });
  s.Get("/readyz", [this](const httplib::Request&, httplib::Response& res) {
    std::vector<std::string> missing;
    const bool ready = node_.withState([&](console::SiteState& st) { return st.ready(wallNs(), &missing); });
    res.set_header("Cache-Control", "no-store");
    if (ready) {
      res.set_content("ready\n", "text/plain");
      return;
    }
    std::string text = "not ready: no status from";
    for (const auto& m : missing) text += " " + m;
    res.status = 503;
    res.set_content(text + "\n", "text/plain");
  });
}

}  // namespace panoptes::console_node
