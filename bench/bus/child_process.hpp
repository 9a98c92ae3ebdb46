#pragma once
// Processes bench_bus starts (its own --peer mode, ddsperf). None outlives
// the run: each is killed when its ChildProcess goes, every live one is
// killed by the SIGINT/SIGTERM/atexit handlers (installChildReaper), and
// each gets PR_SET_PDEATHSIG=SIGKILL so even a SIGKILLed bench_bus (a ctest
// timeout) takes them along.
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <sys/types.h>

namespace panoptes::benchbus {

class ChildProcess {
 public:
  struct Options {
    std::vector<std::string> argv;  // argv[0] is the executable path
    std::vector<std::string> env;   // "NAME=VALUE" set on top of ours
    // Control channel: commands on the child's stdin, replies on its fd 3;
    // the child's stdout then goes to our stderr (its logs stay visible).
    bool control = false;
    // Collect the child's stdout (readOutput); else it goes to /dev/null.
    bool capture_stdout = false;
  };

  // nullptr and *error set when fork/exec failed.
  static std::unique_ptr<ChildProcess> spawn(const Options& options, std::string* error);
  ~ChildProcess();  // stop(0.5)
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // Writes `line` and a newline to the control channel.
  bool send(std::string_view line);
  // The next reply line, or nullopt on timeout / EOF.
  std::optional<std::string> readReply(double timeout_s);
  // Closes the child's stdin (a --peer child exits on EOF).
  void closeInput();
  // Reads stdout until EOF or `timeout_s`; returns all of it so far.
  const std::string& readOutput(double timeout_s);
  // Waits for the exit; true when it exited within `timeout_s`.
  bool waitExit(double timeout_s);
  // SIGTERM, `grace_s` to exit, then SIGKILL; always reaps.
  void stop(double grace_s);
  bool exited() const { return exited_; }
  int exitStatus() const { return status_; }  // as from waitpid

 private:
  ChildProcess() = default;
  bool reap(bool block);

  pid_t pid_ = -1;
  int in_fd_ = -1;      // child's stdin
  int reply_fd_ = -1;   // child's fd 3
  int out_fd_ = -1;     // child's stdout
  std::string reply_buf_;
  std::string output_;
  bool exited_ = false;
  int status_ = 0;
};

// Installs the SIGINT/SIGTERM handlers and the atexit hook that kill every
// live child. Call once, early in main.
void installChildReaper();

}  // namespace panoptes::benchbus
