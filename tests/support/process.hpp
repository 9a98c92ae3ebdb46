#pragma once
// Child processes for tests: spawn with arguments and environment, signal,
// wait with a timeout (a test never hangs on a child), capture stderr.
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <optional>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace panoptes::testing {

class Process {
 public:
  // Starts `argv[0]` with `argv`; `env` entries ("K=V") are added to ours.
  // stdout and stderr go to `log_file` when given.
  Process(std::vector<std::string> argv, std::vector<std::string> env = {}, const std::string& log_file = "") {
    pid_ = fork();
    if (pid_ == 0) {
      for (auto& e : env) putenv(e.data());
      if (!log_file.empty()) {
        const int fd = open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
          dup2(fd, 1);
          dup2(fd, 2);
        }
      }
      // Children must not inherit blocked signals from a test that blocked them.
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
  }
  ~Process() {
    if (running()) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  pid_t pid() const { return pid_; }
  bool running() {
    if (exited_) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      record(status);
      return false;
    }
    return true;
  }
  void signal(int sig) { if (running()) kill(pid_, sig); }
  // Waits up to `timeout` for the exit; the exit code (128+signal when
  // killed by a signal), or nullopt if still running.
  std::optional<int> wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (running()) {
      if (std::chrono::steady_clock::now() >= end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return code_;
  }

 private:
  void record(int status) {
    exited_ = true;
    code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  pid_t pid_ = -1;
  bool exited_ = false;
  int code_ = -1;
};

}  // namespace panoptes::testing
