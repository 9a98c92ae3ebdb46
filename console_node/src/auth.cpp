#include "panoptes/console/auth.hpp"

#include <crypt.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <vector>

namespace panoptes::console {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// crypt(3) of `phrase` with `setting` (a hash); nullopt when libcrypt refuses it.
std::optional<std::string> cryptOf(const std::string& phrase, const std::string& setting) {
  auto data = std::make_unique<crypt_data>();  // about 32 KB: not on the stack
  std::memset(data.get(), 0, sizeof(crypt_data));
  const char* out = crypt_rn(phrase.c_str(), setting.c_str(), data.get(), sizeof(crypt_data));
  if (out == nullptr || out[0] == '*') return std::nullopt;
  return std::string(out);
}

// A hash of a password nobody has, to spend the same time on an unknown user.
const std::string& decoyHash() {
  static const std::string h = [] {
    auto data = std::make_unique<crypt_data>();
    std::memset(data.get(), 0, sizeof(crypt_data));
    const char* setting = crypt_gensalt_rn("$6$", 0, nullptr, 0, data->setting, sizeof data->setting);
    const auto out = setting ? cryptOf("panoptes-decoy", setting) : std::nullopt;
    return out.value_or(std::string());
  }();
  return h;
}

}  // namespace

// ---------------------------------------------------------------- Users

Expected<Users> Users::parse(std::string_view text, const std::string& file) {
  Users u;
  int line_no = 0;
  while (!text.empty()) {
    const auto nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    ++line_no;
    const auto hash_mark = line.find('#');
    if (hash_mark != std::string_view::npos) line = line.substr(0, hash_mark);
    line = trim(line);
    if (line.empty()) continue;
    const std::string where = file + ":" + std::to_string(line_no) + ": ";
    const auto colon = line.find(':');
    if (colon == std::string_view::npos || colon == 0)
      return Error(where + "expected 'name:HASH' (HASH from 'openssl passwd -6')");
    const std::string name(trim(line.substr(0, colon)));
    const std::string hash(trim(line.substr(colon + 1)));
    if (name.empty() || name.size() > 64 ||
        !std::all_of(name.begin(), name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-' || c == '@'; }))
      return Error(where + "user name must be 1-64 letters, digits, '_', '.', '-' or '@'");
    if (hash.empty() || hash[0] != '$') return Error(where + "user '" + name + "': not a crypt(3) hash (DES hashes are refused)");
    if (hash.rfind("$1$", 0) == 0) return Error(where + "user '" + name + "': MD5 ($1$) hashes are too weak; use 'openssl passwd -6'");
    // A whole hash gives back a hash of its own length and setting (a bare
    // setting such as "$6$" would be taken as a salt by crypt).
    const auto probe = cryptOf("probe", hash);
    const auto setting = hash.rfind('$');
    if (!probe || probe->size() != hash.size() || setting < 3 || probe->compare(0, setting, hash, 0, setting) != 0)
      return Error(where + "user '" + name + "': libcrypt does not know this hash");
    if (!u.hashes_.emplace(name, hash).second) return Error(where + "user '" + name + "' is listed twice");
  }
  if (u.hashes_.empty()) return Error(file + ": no user (lines 'name:HASH')");
  return u;
}

bool Users::verify(const std::string& user, const std::string& password) const {
  const auto it = hashes_.find(user);
  const std::string& hash = it != hashes_.end() ? it->second : decoyHash();
  const auto got = cryptOf(password, hash);
  const bool same = got && constantTimeEquals(*got, hash);
  return same && it != hashes_.end();
}

// ---------------------------------------------------------------- Sessions

Sessions::Sessions(Nanos lifetime, std::size_t max_sessions) : lifetime_(lifetime), max_(std::max<std::size_t>(1, max_sessions)) {}

void Sessions::create(const std::string& token, const std::string& user, const std::string& csrf, Nanos now) {
  for (auto it = sessions_.begin(); it != sessions_.end();) it = it->second.expires_ns <= now ? sessions_.erase(it) : std::next(it);
  while (sessions_.size() >= max_) {
    auto first = std::min_element(sessions_.begin(), sessions_.end(),
                                  [](const auto& a, const auto& b) { return a.second.expires_ns < b.second.expires_ns; });
    sessions_.erase(first);
  }
  sessions_[token] = Session{user, csrf, now + lifetime_};
}

std::optional<Session> Sessions::check(const std::string& token, Nanos now) {
  const auto it = sessions_.find(token);
  if (it == sessions_.end()) return std::nullopt;
  if (it->second.expires_ns <= now) {
    sessions_.erase(it);
    return std::nullopt;
  }
  return it->second;
}

void Sessions::remove(const std::string& token) { sessions_.erase(token); }

// ---------------------------------------------------------------- LoginThrottle

void LoginThrottle::expire(Nanos now) {
  while (!failures_.empty() && failures_.front() <= now - window_) failures_.pop_front();
}

bool LoginThrottle::allowed(Nanos now) {
  expire(now);
  return failures_.size() < max_;
}

void LoginThrottle::failed(Nanos now) {
  expire(now);
  failures_.push_back(now);
}

Nanos LoginThrottle::retryAfter(Nanos now) {
  expire(now);
  if (failures_.size() < max_) return 0;
  return failures_.front() + window_ - now;
}

// ---------------------------------------------------------------- helpers

Expected<std::string> parseToken(std::string_view text, const std::string& file) {
  const auto nl = text.find('\n');
  const std::string_view first = trim(text.substr(0, nl));
  if (nl != std::string_view::npos && !trim(text.substr(nl + 1)).empty())
    return Error(file + ": the token file holds one line");
  if (first.size() < 16) return Error(file + ": the token must be at least 16 characters");
  if (!std::all_of(first.begin(), first.end(), [](char c) { return c > ' ' && c < 127; }))
    return Error(file + ": the token must be printable ASCII without spaces");
  return std::string(first);
}

bool constantTimeEquals(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0;
}

std::optional<std::string> cookieValue(std::string_view header, std::string_view name) {
  while (!header.empty()) {
    const auto semi = header.find(';');
    std::string_view part = trim(header.substr(0, semi));
    header = semi == std::string_view::npos ? std::string_view() : header.substr(semi + 1);
    const auto eq = part.find('=');
    if (eq == std::string_view::npos) continue;
    if (trim(part.substr(0, eq)) == name) return std::string(trim(part.substr(eq + 1)));
  }
  return std::nullopt;
}

std::optional<std::string> bearerToken(std::string_view authorization) {
  authorization = trim(authorization);
  constexpr std::string_view kScheme = "Bearer ";
  if (authorization.size() <= kScheme.size()) return std::nullopt;
  std::string scheme(authorization.substr(0, kScheme.size()));
  std::transform(scheme.begin(), scheme.end(), scheme.begin(), [](unsigned char c) { return std::tolower(c); });
  if (scheme != "bearer ") return std::nullopt;
  const std::string_view token = trim(authorization.substr(kScheme.size()));
  if (token.empty()) return std::nullopt;
  return std::string(token);
}

std::string toHex(std::span<const std::uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(bytes.size() * 2);
  for (const auto b : bytes) {
    out += kDigits[b >> 4];
    out += kDigits[b & 15];
  }
  return out;
}

}  // namespace panoptes::console
