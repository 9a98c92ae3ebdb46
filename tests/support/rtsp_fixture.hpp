#pragma once
// The test RTSP server (panoptes_test_rtsp, tests/support/rtsp_server.cpp)
// as a child process: started with its arguments, its port read from the
// "port N" line it prints once it listens. For the RTSP tests and
// bench_capture.
#include <chrono>
#include <csignal>
#include <fstream>
#include <iterator>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "support/files.hpp"
#include "support/process.hpp"

namespace panoptes::testing {

class RtspServer {
 public:
  // `exe`: the panoptes_test_rtsp binary; its output goes to `log`. port()
  // is 0 when it did not listen within 10 s.
  RtspServer(const std::string& exe, const std::string& log, std::vector<std::string> args) {
    std::vector<std::string> argv = {exe};
    argv.insert(argv.end(), args.begin(), args.end());
    proc_ = std::make_unique<Process>(argv, std::vector<std::string>{}, log, true);
    static const std::regex re("port ([0-9]+)");
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < end && proc_->running()) {
      std::smatch m;
      const std::string text = slurp(log);
      if (std::regex_search(text, m, re)) {
        port_ = std::stoi(m[1]);
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  int port() const { return port_; }
  void stop() {
    proc_->signal(SIGTERM);
    if (!proc_->wait(std::chrono::seconds(5))) proc_.reset();  // killed with its group
  }

 private:
  std::unique_ptr<Process> proc_;
  int port_ = 0;
};

}  // namespace panoptes::testing
