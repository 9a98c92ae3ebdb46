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
  // stdout and stderr go to `log_file` when given. With `own_group` the
  // child leads a process group of its own, and the destructor kills it and
  // everything it started (no strays when a test fails midway).
  // When fork fails the process counts as exited with code 127.
  Process(std::vector<std::string> argv, std::vector<std::string> env = {}, const std::string& log_file = "",
          bool own_group = false)
      : own_group_(own_group) {
    pid_ = fork();
    if (pid_ == 0) {
      if (own_group) setpgid(0, 0);
      for (auto& e : env) putenv(e.data());
      if (!log_file.empty()) {
        const int fd = open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
          dup2(fd, 1);
          dup2(fd, 2);
        }
      }
      // Children must not inherit blocked signals from a test that blocked
      // them, nor a SIGINT or SIGTERM ignored by whatever started the test
      // (a shell starts its background commands with SIGINT ignored): what
      // a test starts and signals has the defaults.
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    if (pid_ < 0) {
      // Never a pid of -1 to kill() or waitpid(): that is every process.
      exited_ = true;
      code_ = 127;
      return;
    }
    if (own_group) setpgid(pid_, pid_);  // also here: the group exists when the constructor returns
  }
  ~Process() {
    if (pid_ <= 0) return;
    if (own_group_) kill(-pid_, SIGKILL);  // what it started too, even once it has exited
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
  bool own_group_ = false;
  pid_t pid_ = -1;
  bool exited_ = false;
  int code_ = -1;
};

}  // namespace panoptes::testing
