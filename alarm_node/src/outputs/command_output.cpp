// Command hook: runs argv with the alarm JSON on its standard input, its
// standard output to /dev/null; killed (its whole process group) once
// timeout_s has passed, so a hanging hook costs at most timeout_s.
// Exit 0: delivered; exit 75 (EX_TEMPFAIL), killed or timed out: tried
// again; any other exit, or a program that does not start: refused. The
// hook gets a clean environment (PATH, LANG and the sink's `env`) and none
// of the node's file descriptors but stderr: no credentials of the node's
// environment, no DDS or broker socket, no outbox file.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "panoptes/alarm/sinks.hpp"

namespace panoptes::alarm {
namespace {

using Clock = std::chrono::steady_clock;

class CommandOutput final : public AlarmOutput {
 public:
  explicit CommandOutput(const config::CommandSink& config)
      : argv_(config.argv().begin(), config.argv().end()),
        env_{"PATH=/usr/local/bin:/usr/bin:/bin", "LANG=C.UTF-8"},
        timeout_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(config.timeout_s()))) {
    for (const auto& e : config.env()) {
      const std::string name = e.substr(0, e.find('=') + 1);
      std::erase_if(env_, [&](const std::string& x) { return x.rfind(name, 0) == 0; });  // the sink's wins
      env_.push_back(e);
    }
  }

  Delivery deliver(const msg::Alarm&, const std::string& json) override {
    const auto deadline = Clock::now() + timeout_;
    int in[2];
    if (pipe2(in, O_CLOEXEC) != 0) return Delivery::Retry;
    const pid_t pid = spawn(in[0]);
    close(in[0]);
    if (pid <= 0) {
      close(in[1]);
      return Delivery::Rejected;
    }
    feed(in[1], json, deadline);
    close(in[1]);
    return reap(pid, deadline);
  }

  void cancel() override { cancelled_ = true; }

 private:
  pid_t spawn(int stdin_fd) {
    std::vector<char*> argv;
    for (std::string& a : argv_) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_adddup2(&files, stdin_fd, STDIN_FILENO);
    posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addclosefrom_np(&files, STDERR_FILENO + 1);  // the node's sockets and files
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    // Own process group, so a timeout kills the hook's children too; no
    // blocked signals inherited from the node's threads.
    sigset_t none;
    sigemptyset(&none);
    sigset_t defaults;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGPIPE);
    posix_spawnattr_setpgroup(&attr, 0);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK |
                                        POSIX_SPAWN_SETSIGDEF);
    pid_t pid = 0;
    std::vector<char*> envp;
    for (std::string& e : env_) envp.push_back(e.data());
    envp.push_back(nullptr);
    const int rc = posix_spawnp(&pid, argv[0], &files, &attr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&files);
    posix_spawnattr_destroy(&attr);
    return rc == 0 ? pid : -1;
  }

  // Writes the JSON without ever blocking past the deadline; a hook that
  // does not read its input just does not get it (EPIPE, SIGPIPE is
  // blocked on the sink's thread and taken back here).
  void feed(int fd, const std::string& json, Clock::time_point deadline) const {
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    std::size_t off = 0;
    while (off < json.size() && !cancelled_) {
      const ssize_t n = write(fd, json.data() + off, json.size() - off);
      if (n > 0) {
        off += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EPIPE) {
        sigset_t pipe;
        sigemptyset(&pipe);
        sigaddset(&pipe, SIGPIPE);
        const timespec zero{0, 0};
        sigtimedwait(&pipe, nullptr, &zero);
        return;
      }
      if (n < 0 && errno != EAGAIN && errno != EINTR) return;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return;
      pollfd p{fd, POLLOUT, 0};
      poll(&p, 1, static_cast<int>(std::min<std::int64_t>(left.count(), 50)));
    }
  }

  // Waits for the hook until the deadline, then kills its process group.
  Delivery reap(pid_t pid, Clock::time_point deadline) const {
    int status = 0;
    while (true) {
      const pid_t r = waitpid(pid, &status, WNOHANG);
      if (r == pid) {
        if (!WIFEXITED(status)) return Delivery::Retry;  // a signal
        if (WEXITSTATUS(status) == 0) return Delivery::Sent;
        return WEXITSTATUS(status) == kTempFail ? Delivery::Retry : Delivery::Rejected;
      }
      if (r < 0 && errno != EINTR) return Delivery::Retry;
      if (Clock::now() >= deadline || cancelled_) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    kill(-pid, SIGKILL);
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    return Delivery::Retry;
  }

  static constexpr int kTempFail = 75;  // EX_TEMPFAIL

  std::vector<std::string> argv_;
  std::vector<std::string> env_;  // NAME=value
  const Clock::duration timeout_;
  std::atomic<bool> cancelled_{false};
};

}  // namespace

std::unique_ptr<AlarmOutput> makeCommandOutput(const config::CommandSink& config,
                                               std::string* error) {
  if (config.argv_size() == 0 || config.argv(0).empty()) {
    *error = "argv: a command hook needs a program";
    return nullptr;
  }
  if (config.timeout_s() <= 0) {
    *error = "timeout_s: must be > 0";
    return nullptr;
  }
  for (int i = 0; i < config.env_size(); ++i) {
    const std::string& e = config.env(i);
    const auto eq = e.find('=');
    bool ok = eq != std::string::npos && eq > 0 && !std::isdigit(static_cast<unsigned char>(e[0]));
    for (std::size_t k = 0; ok && k < eq; ++k) ok = std::isalnum(static_cast<unsigned char>(e[k])) || e[k] == '_';
    for (std::size_t k = 0; ok && k < e.size(); ++k) ok = e[k] != '\0' && e[k] != '\n';
    if (!ok) {
      *error = "env[" + std::to_string(i) + "]: must be NAME=value (a name of letters, digits and _)";
      return nullptr;
    }
  }
  return std::make_unique<CommandOutput>(config);
}

}  // namespace panoptes::alarm
