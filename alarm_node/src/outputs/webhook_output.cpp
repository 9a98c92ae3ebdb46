// HTTP webhook: POST of the alarm JSON with libcurl, a timeout per attempt
// and retries with exponential backoff (backoff_s, doubled each retry).
#include <curl/curl.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <mutex>

#include "panoptes/alarm/sinks.hpp"

namespace panoptes::alarm {
namespace {

class WebhookOutput final : public AlarmOutput {
 public:
  explicit WebhookOutput(const config::WebhookSink& config) : config_(config) {}

  // Retries connection errors, timeouts and 5xx; a 4xx other than 408 and
  // 429 says the request itself is refused, so it is not repeated.
  bool deliver(const msg::Alarm&, const std::string& json) override {
    double backoff_s = config_.backoff_s();
    for (std::uint32_t attempt = 0;; ++attempt) {
      const long status = post(json);
      if (status >= 200 && status < 300) return true;
      const bool refused = status >= 400 && status < 500 && status != 408 && status != 429;
      if (refused || attempt >= config_.retries() || sleepUnlessCancelled(backoff_s)) return false;
      backoff_s *= 2;
      ++retries_;
    }
  }

  void cancel() override {
    {
      std::lock_guard lock(mutex_);
      cancelled_ = true;
    }
    cancelled_flag_ = true;
    wake_.notify_all();
  }

  std::uint64_t retries() const override { return retries_; }

 private:
  // True when cancelled during the sleep.
  bool sleepUnlessCancelled(double seconds) {
    std::unique_lock lock(mutex_);
    return wake_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return cancelled_; });
  }

  static std::size_t discard(char*, std::size_t size, std::size_t n, void*) { return size * n; }

  // Aborts a transfer in progress when cancelled.
  static int progress(void* self, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
    return static_cast<WebhookOutput*>(self)->cancelled_flag_.load() ? 1 : 0;
  }

  // The HTTP status, or 0 when no response came (refused, timeout, cancel).
  long post(const std::string& json) {
    CURL* curl = curl_easy_init();
    if (!curl) return 0;
    curl_slist* headers = curl_slist_append(nullptr, "Content-Type: application/json");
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
  std::mutex mutex_;
  std::condition_variable wake_;
  bool cancelled_ = false;
  std::atomic<bool> cancelled_flag_{false};
  std::atomic<std::uint64_t> retries_{0};
};

}  // namespace

std::unique_ptr<AlarmOutput> makeWebhookOutput(const config::WebhookSink& config,
                                               std::string* error) {
  const std::string& url = config.url();
  if (url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0) {
    *error = "url: must start with http:// or https:// (got '" + url + "')";
    return nullptr;
  }
  if (config.timeout_s() <= 0 || config.backoff_s() < 0) {
    *error = "timeout_s must be > 0 and backoff_s >= 0";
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
