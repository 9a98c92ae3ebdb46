#include "panoptes/common/shutdown.hpp"

#include <csignal>
#include <cstdlib>
#include <pthread.h>
#include <thread>

namespace panoptes {

ShutdownSignal& ShutdownSignal::install() {
  static ShutdownSignal* instance = [] {
    auto* s = new ShutdownSignal();  // lives for the process: the waiter thread uses it
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread([s, set] {
      for (int n = 0;; ++n) {
        int sig = 0;
        if (sigwait(&set, &sig) != 0) continue;
        if (n > 0) {
          // A second signal while stopping: the user means it.
          std::_Exit(128 + sig);
        }
        s->signal_ = sig;
        s->requestStop();
      }
    }).detach();
    return s;
  }();
  return *instance;
}

void ShutdownSignal::requestStop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
}

}  // namespace panoptes
