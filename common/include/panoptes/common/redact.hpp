#pragma once
// Credentials out of what is printed: every log line, status detail and
// config-check message that shows a URL shows it through maskCredentials.
#include <string>

namespace panoptes {

// `url` with the password of its user info masked: "rtsp://u:***@host/x"
// (a user without a password, or a URL without user info, as it is).
inline std::string maskCredentials(const std::string& url) {
  const auto scheme = url.find("://");
  if (scheme == std::string::npos) return url;
  const auto start = scheme + 3;
  const auto end = url.find_first_of("/?#", start);  // the authority ends here
  const auto at = url.rfind('@', end == std::string::npos ? std::string::npos : end);
  if (at == std::string::npos || at < start) return url;
  const auto colon = url.find(':', start);
  if (colon == std::string::npos || colon > at) return url;  // a user without a password
  return url.substr(0, colon + 1) + "***" + url.substr(at);
}

}  // namespace panoptes
