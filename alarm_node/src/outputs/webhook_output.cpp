// HTTP webhook: one POST of the alarm JSON per attempt with libcurl, its
// idempotency key in the Idempotency-Key header, a timeout per attempt.
// The sink's worker tries again (backoff, from the outbox).
#include <curl/curl.h>

#include <atomic>
#include <cmath>

#include "panoptes/alarm/sinks.hpp"

namespace panoptes::alarm {
namespace {

class WebhookOutput final : public AlarmOutput {
 public:
  explicit WebhookOutput(const config::WebhookSink& config) : config_(config) {}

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
    if (!key.empty()) {
      std::string header = "Idempotency-Key: " + key;
      for (char& c : header)  // no control character can end or split the header
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '_';
      headers = curl_slist_append(headers, header.c_str());
    }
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
  std::atomic<bool> cancelled_{false};
};

}  // namespace

std::unique_ptr<AlarmOutput> makeWebhookOutput(const config::WebhookSink& config,
                                               std::string* error) {
  const std::string& url = config.url();
  if (url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0) {
    *error = "url: must start with http:// or https:// (got '" + url + "')";
    return nullptr;
  }
  if (config.timeout_s() <= 0) {
    *error = "timeout_s: must be > 0";
    return nullptr;
  }
  static const CURLcode init = curl_global_init(CURL_GLOBAL_DEFAULT);
  if (init != CURLE_OK) {
    *error = "libcurl initialisation failed";
    return nullptr;
  }
  return std::make_unique<WebhookOutput>(config);
}

}  // namespace panoptes::alarm
