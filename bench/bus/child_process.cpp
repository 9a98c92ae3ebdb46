#include "child_process.hpp"

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace panoptes::benchbus {

namespace {

// Live children, for the signal handler (only lock-free atomics there).
std::array<std::atomic<pid_t>, 64> g_children{};

void remember(pid_t pid) {
  for (auto& slot : g_children) {
    pid_t empty = 0;
    if (slot.compare_exchange_strong(empty, pid)) return;
  }
}

void forget(pid_t pid) {
  for (auto& slot : g_children) {
    pid_t p = pid;
    if (slot.compare_exchange_strong(p, 0)) return;
  }
}

void killAll(int sig) {
  for (auto& slot : g_children) {
    const pid_t p = slot.load();
    if (p > 0) ::kill(p, sig);
  }
}

extern "C" void onFatalSignal(int sig) {
  killAll(SIGKILL);
  for (auto& slot : g_children) {  // reap them: no zombie is left behind either
    const pid_t p = slot.load();
    if (p > 0) ::waitpid(p, nullptr, 0);
  }
  ::_exit(128 + sig);
}

extern "C" void onExit() { killAll(SIGKILL); }

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Waits until `fd` is readable; false on timeout.
bool readable(int fd, double timeout_s) {
  pollfd p{fd, POLLIN, 0};
  const int ms = timeout_s <= 0 ? 0 : static_cast<int>(timeout_s * 1000) + 1;
  for (;;) {
    const int rc = ::poll(&p, 1, ms);
    if (rc < 0 && errno == EINTR) continue;
    return rc > 0;
  }
}

void closeFd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

}  // namespace

void installChildReaper() {
  struct sigaction sa {};
  sa.sa_handler = &onFatalSignal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
  ::sigaction(SIGHUP, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a dead child's pipe is an error value, not a death
  std::atexit(&onExit);
}

std::unique_ptr<ChildProcess> ChildProcess::spawn(const Options& o, std::string* error) {
  if (o.argv.empty()) {
    *error = "no command";
    return nullptr;
  }
  int in_pipe[2] = {-1, -1}, reply_pipe[2] = {-1, -1}, out_pipe[2] = {-1, -1};
  auto fail = [&](const std::string& what) {
    *error = what + ": " + std::strerror(errno);
    for (int* p : {in_pipe, reply_pipe, out_pipe})
      for (int i = 0; i < 2; ++i)
        if (p[i] >= 0) ::close(p[i]);
    return nullptr;
  };
  if (o.control && (::pipe2(in_pipe, O_CLOEXEC) != 0 || ::pipe2(reply_pipe, O_CLOEXEC) != 0)) return fail("pipe");
  if (o.capture_stdout && ::pipe2(out_pipe, O_CLOEXEC) != 0) return fail("pipe");

  // Everything the child needs is prepared before fork (no allocation after).
  std::vector<std::string> env_strings;
  for (char** e = environ; *e; ++e) {
    const std::string_view kv(*e);
    bool overridden = false;
    for (const auto& mine : o.env)
      if (kv.substr(0, kv.find('=') + 1) == std::string_view(mine).substr(0, mine.find('=') + 1)) overridden = true;
    if (!overridden) env_strings.emplace_back(kv);
  }
  for (const auto& mine : o.env) env_strings.push_back(mine);
  std::vector<char*> envp, argv;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  std::vector<std::string> argv_strings = o.argv;
  for (auto& s : argv_strings) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();

  const pid_t pid = ::fork();
  if (pid < 0) return fail("fork");
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
    ::setpgid(0, 0);  // a terminal's Ctrl-C goes to us; we pass it on
    if (o.control) {
      ::dup2(in_pipe[0], 0);
      ::dup2(reply_pipe[1], 3);
      ::dup2(2, 1);
    } else {
      const int null = ::open("/dev/null", O_RDWR);
      ::dup2(null, 0);
      if (!o.capture_stdout) ::dup2(null, 1);
    }
    if (o.capture_stdout) ::dup2(out_pipe[1], 1);
    ::execve(argv[0], argv.data(), envp.data());
    ::_exit(127);
  }
  remember(pid);
  std::unique_ptr<ChildProcess> c(new ChildProcess());
  c->pid_ = pid;
  if (o.control) {
    ::close(in_pipe[0]);
    ::close(reply_pipe[1]);
    c->in_fd_ = in_pipe[1];
    c->reply_fd_ = reply_pipe[0];
  }
  if (o.capture_stdout) {
    ::close(out_pipe[1]);
    c->out_fd_ = out_pipe[0];
  }
  return c;
}

ChildProcess::~ChildProcess() {
  stop(0.5);
  closeFd(in_fd_);
  closeFd(reply_fd_);
  closeFd(out_fd_);
}

bool ChildProcess::send(std::string_view line) {
  if (in_fd_ < 0) return false;
  std::string s(line);
  s += '\n';
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = ::write(in_fd_, s.data() + done, s.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

std::optional<std::string> ChildProcess::readReply(double timeout_s) {
  if (reply_fd_ < 0) return std::nullopt;
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const auto nl = reply_buf_.find('\n');
    if (nl != std::string::npos) {
      std::string line = reply_buf_.substr(0, nl);
      reply_buf_.erase(0, nl + 1);
      return line;
    }
    const double left = timeout_s - since(t0);
    if (left <= 0 || !readable(reply_fd_, left)) return std::nullopt;
    char buf[512];
    const ssize_t n = ::read(reply_fd_, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return std::nullopt;  // EOF: the child is gone
    reply_buf_.append(buf, static_cast<std::size_t>(n));
  }
}

void ChildProcess::closeInput() { closeFd(in_fd_); }

const std::string& ChildProcess::readOutput(double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (out_fd_ >= 0) {
    const double left = timeout_s - since(t0);
    if (left <= 0 || !readable(out_fd_, left)) break;
    char buf[4096];
    const ssize_t n = ::read(out_fd_, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      closeFd(out_fd_);
      break;
    }
    output_.append(buf, static_cast<std::size_t>(n));
  }
  return output_;
}

bool ChildProcess::reap(bool block) {
  if (exited_) return true;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, block ? 0 : WNOHANG);
  if (r == pid_ || (r < 0 && errno == ECHILD)) {
    exited_ = true;
    status_ = st;
    forget(pid_);
  }
  return exited_;
}

bool ChildProcess::waitExit(double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!reap(false)) {
    if (since(t0) >= timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

void ChildProcess::stop(double grace_s) {
  if (pid_ <= 0 || reap(false)) return;
  ::kill(pid_, SIGTERM);
  if (!waitExit(grace_s)) {
    ::kill(pid_, SIGKILL);
    reap(true);
  }
}

}  // namespace panoptes::benchbus
