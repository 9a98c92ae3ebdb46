#pragma once
// Who may use the console (docs/console.md, Access): the users of the
// password file, sessions that expire, a bearer token for scrapers, and a
// brake on password guessing. No clock and no randomness here: the adapter
// passes `now` and draws tokens (OpenSSL's RAND_bytes).

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "panoptes/common/expected.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::console {

// The password file: lines "name:HASH" with HASH a crypt(3) hash that
// libcrypt knows ("openssl passwd -6": $6$, "mkpasswd -m yescrypt": $y$,
// $5$, $2b$, $7$, $gy$); '#' starts a comment; blank lines are skipped.
// DES and MD5 ($1$) hashes are refused as too weak.
class Users {
 public:
  // Errors name `file` and the line ("console.passwd:3: ...").
  static Expected<Users> parse(std::string_view text, const std::string& file);
  // True when `user` is in the file and `password` matches its hash. Takes
  // as long for an unknown user as for a known one.
  bool verify(const std::string& user, const std::string& password) const;
  std::size_t size() const { return hashes_.size(); }

 private:
  std::map<std::string, std::string> hashes_;
};

struct Session {
  std::string user;
  std::string csrf;     // sent back as X-Panoptes-Csrf on every POST
  Nanos expires_ns = 0;
};

class Sessions {
 public:
  explicit Sessions(Nanos lifetime, std::size_t max_sessions = 256);
  // `token` and `csrf` are random strings drawn by the caller. When full,
  // the session that expires first goes.
  void create(const std::string& token, const std::string& user, const std::string& csrf, Nanos now);
  // The session of `token` while it lasts; an expired one is removed.
  std::optional<Session> check(const std::string& token, Nanos now);
  void remove(const std::string& token);
  std::size_t size() const { return sessions_.size(); }
  Nanos lifetime() const { return lifetime_; }

 private:
  Nanos lifetime_;
  std::size_t max_;
  std::map<std::string, Session> sessions_;
};

// At most `max_failures` failed logins within `window`; beyond, logins are
// refused until the oldest failure leaves the window.
class LoginThrottle {
 public:
  LoginThrottle(std::size_t max_failures = 5, Nanos window = 60 * kNsPerSecond)
      : max_(max_failures), window_(window) {}
  bool allowed(Nanos now);
  void failed(Nanos now);
  // How long until a login is allowed again (0 when it is).
  Nanos retryAfter(Nanos now);

 private:
  void expire(Nanos now);
  std::size_t max_;
  Nanos window_;
  std::deque<Nanos> failures_;
};

// The scrapers' token file: one line of at least 16 characters.
Expected<std::string> parseToken(std::string_view text, const std::string& file);

bool constantTimeEquals(std::string_view a, std::string_view b);
// The value of cookie `name` in a Cookie header ("a=1; b=2").
std::optional<std::string> cookieValue(std::string_view header, std::string_view name);
// The token of "Authorization: Bearer TOKEN".
std::optional<std::string> bearerToken(std::string_view authorization);
std::string toHex(std::span<const std::uint8_t> bytes);

}  // namespace panoptes::console
