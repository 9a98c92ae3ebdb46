// HTTP webhook: one POST of the alarm JSON per attempt with libcurl, its
// idempotency key in the Idempotency-Key header, a timeout per attempt.
// The sink's worker tries again (backoff, from the outbox). Over https://
// the server's certificate is verified (tls.ca_file, else the system's
// CAs); an Authorization header and an HMAC signature of each POST come
// from secret files named in the site.
#include <curl/curl.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <ctime>
#include <utility>
#include <vector>

#include "panoptes/alarm/sinks.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/redact.hpp"

namespace panoptes::alarm {
namespace {

// A header line with no control character that could end or split it.
std::string headerLine(const std::string& name, const std::string& value) {
  std::string h = name + ": " + value;
  for (char& c : h)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '_';
  return h;
}

class WebhookOutput final : public AlarmOutput {
 public:
  WebhookOutput(const config::WebhookSink& config, std::string authorization, std::string hmac_secret)
      : config_(config), authorization_(std::move(authorization)), hmac_secret_(std::move(hmac_secret)) {}

  // Connection errors, timeouts, 408, 429 and 5xx are worth another
  // attempt; another 4xx says the request itself is refused.
  Delivery deliver(const msg::Alarm& alarm, const std::string& json) override {
    const long status = post(alarm.idempotency_key(), json);
    if (status >= 200 && status < 300) return Delivery::Sent;
    const bool refused = status >= 400 && status < 500 && status != 408 && status != 429;
    return refused ? Delivery::Rejected : Delivery::Retry;
  }

  void cancel() override { cancelled_ = true; }

 private:
  static std::size_t discard(char*, std::size_t size, std::size_t n, void*) { return size * n; }

  // Aborts a transfer in progress when cancelled.
  static int progress(void* self, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
    return static_cast<WebhookOutput*>(self)->cancelled_.load() ? 1 : 0;
  }

  // The HTTP status, or 0 when no response came (refused, timeout, cancel).
  long post(const std::string& key, const std::string& json) {
    if (cancelled_) return 0;
    CURL* curl = curl_easy_init();
    if (!curl) return 0;
    curl_slist* headers = curl_slist_append(nullptr, "Content-Type: application/json");
    if (!key.empty()) headers = curl_slist_append(headers, headerLine("Idempotency-Key", key).c_str());
    if (!authorization_.empty()) headers = curl_slist_append(headers, headerLine("Authorization", authorization_).c_str());
    if (!hmac_secret_.empty()) {
      const std::string timestamp = std::to_string(static_cast<long long>(std::time(nullptr)));
      headers = curl_slist_append(headers, headerLine("X-Panoptes-Timestamp", timestamp).c_str());
      headers = curl_slist_append(
          headers, headerLine("X-Panoptes-Signature", webhookSignature(hmac_secret_, timestamp, json)).c_str());
    }
    const config::TlsClient& tls = config_.tls();
    if (!tls.ca_file().empty()) curl_easy_setopt(curl, CURLOPT_CAINFO, tls.ca_file().c_str());
    if (!tls.certificate_file().empty()) {
      curl_easy_setopt(curl, CURLOPT_SSLCERT, tls.certificate_file().c_str());
      curl_easy_setopt(curl, CURLOPT_SSLKEY, tls.key_file().c_str());
    }
    curl_easy_setopt(curl, CURLOPT_SSL_VERIFYPEER, 1L);
    curl_easy_setopt(curl, CURLOPT_SSL_VERIFYHOST, 2L);
    curl_easy_setopt(curl, CURLOPT_PROTOCOLS_STR, "http,https");
    const long timeout_ms = std::lround(config_.timeout_s() * 1000);
    curl_easy_setopt(curl, CURLOPT_URL, config_.url().c_str());
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
    curl_easy_setopt(curl, CURLOPT_POSTFIELDS, json.data());
    curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(json.size()));
    curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, timeout_ms);
    curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, timeout_ms);
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(curl, CURLOPT_PROXY, "");  // never through an environment proxy
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, &WebhookOutput::discard);
    curl_easy_setopt(curl, CURLOPT_NOPROGRESS, 0L);
    curl_easy_setopt(curl, CURLOPT_XFERINFOFUNCTION, &WebhookOutput::progress);
    curl_easy_setopt(curl, CURLOPT_XFERINFODATA, this);
    const CURLcode rc = curl_easy_perform(curl);
    long status = 0;
    curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
    curl_slist_free_all(headers);
    curl_easy_cleanup(curl);
    return rc == CURLE_OK ? status : 0;
  }

  const config::WebhookSink config_;
  const std::string authorization_, hmac_secret_;
  std::atomic<bool> cancelled_{false};
};

bool readable(const std::string& path) { return ::access(path.c_str(), R_OK) == 0; }

}  // namespace

std::string webhookSignature(const std::string& secret, const std::string& timestamp, const std::string& body) {
  const std::string signed_text = timestamp + "." + body;
  unsigned char mac[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  HMAC(EVP_sha256(), secret.data(), static_cast<int>(secret.size()),
       reinterpret_cast<const unsigned char*>(signed_text.data()), signed_text.size(), mac, &len);
  static const char* hex = "0123456789abcdef";
  std::string out = "sha256=";
  for (unsigned int i = 0; i < len; ++i) {
    out += hex[mac[i] >> 4];
    out += hex[mac[i] & 15];
  }
  return out;
}

std::unique_ptr<AlarmOutput> makeWebhookOutput(const config::WebhookSink& config, std::string* error,
                                               std::vector<std::string>* warnings) {
  const std::string& url = config.url();
  const bool https = url.rfind("https://", 0) == 0;
  if (url.rfind("http://", 0) != 0 && !https) {
    *error = "url: must start with http:// or https:// (got '" + maskCredentials(url) + "')";
    return nullptr;
  }
  if (config.timeout_s() <= 0) {
    *error = "timeout_s: must be > 0";
    return nullptr;
  }
  if (config.has_tls() && !https) {
    *error = "tls: only for an https:// url";
    return nullptr;
  }
  const config::TlsClient& tls = config.tls();
  if (tls.certificate_file().empty() != tls.key_file().empty()) {
    *error = "tls: give both certificate_file and key_file, or neither";
    return nullptr;
  }
  for (const auto& [field, path] : {std::pair<const char*, const std::string*>{"tls.ca_file", &tls.ca_file()},
                                    {"tls.certificate_file", &tls.certificate_file()},
                                    {"tls.key_file", &tls.key_file()}})
    if (!path->empty() && !readable(*path)) {
      *error = std::string(field) + ": cannot read '" + *path + "'";
      return nullptr;
    }
  std::string secrets[2];
  const std::pair<const char*, const std::string*> files[2] = {{"auth_header_file", &config.auth_header_file()},
                                                               {"hmac_secret_file", &config.hmac_secret_file()}};
  for (int i = 0; i < 2; ++i) {
    if (files[i].second->empty()) continue;
    std::string why, warning;
    auto secret = config::readSecretFile(*files[i].second, &why, &warning);
    if (!secret) {
      *error = std::string(files[i].first) + ": " + why;
      return nullptr;
    }
    if (!warning.empty() && warnings) warnings->push_back(std::string(files[i].first) + ": " + warning);
    secrets[i] = std::move(*secret);
  }
  static const CURLcode init = curl_global_init(CURL_GLOBAL_DEFAULT);
  if (init != CURLE_OK) {
    *error = "libcurl initialisation failed";
    return nullptr;
  }
  return std::make_unique<WebhookOutput>(config, std::move(secrets[0]), std::move(secrets[1]));
}

}  // namespace panoptes::alarm
