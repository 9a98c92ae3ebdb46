#pragma once
// A clean stop on SIGINT/SIGTERM (or requested in code), for the nodes and
// the tools.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>

namespace panoptes {

// A stop requested by SIGINT/SIGTERM (or in code). Signals are blocked in
// every thread and taken by a dedicated sigwait thread, which sets the flag
// and notifies the condition variable: safe, unlike doing it in a handler.
class ShutdownSignal {
 public:
  // Blocks SIGINT and SIGTERM in the calling thread (call before creating
  // any other thread, so they inherit the mask) and starts the waiter.
  static ShutdownSignal& install();

  void requestStop();
  bool stopRequested() const { return stop_.load(); }
  // Sleeps up to `d`; true if a stop was requested (before or meanwhile).
  template <class Rep, class Period>
  bool waitFor(std::chrono::duration<Rep, Period> d) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, d, [&] { return stop_.load(); });
  }
  void wait() {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return stop_.load(); });
  }
  int signalNumber() const { return signal_.load(); }

 private:
  ShutdownSignal() = default;
  std::atomic<bool> stop_{false};
  std::atomic<int> signal_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
};

}  // namespace panoptes
