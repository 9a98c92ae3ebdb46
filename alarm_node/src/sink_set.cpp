// SinkSet: one worker thread and bounded queue per output; the log and
// JSON-lines outputs.
#include <google/protobuf/util/json_util.h>
#include <pthread.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <exception>
#include <mutex>
#include <set>
#include <thread>

#include "panoptes/alarm/sinks.hpp"

namespace panoptes::alarm {

std::string alarmJson(const msg::Alarm& alarm) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  std::string json;
  if (!google::protobuf::util::MessageToJsonString(alarm, &json, options).ok()) return "{}";
  return json;
}

std::string alarmLogLine(const msg::Alarm& alarm) {
  std::string line = "alarm " + msg::AlarmState_Name(alarm.state()) + " " +
                     msg::Severity_Name(alarm.severity()) + " " + alarm.alarm_id() + " rule=" +
                     alarm.rule_id() + " (" + alarm.rule_kind() + ")";
  if (alarm.target_ids_size() > 0) {
    line += " targets=";
    for (int i = 0; i < alarm.target_ids_size(); ++i) {
      line += (i ? "," : "") + std::to_string(alarm.target_ids(i));
    }
  }
  char where[64];
  std::snprintf(where, sizeof where, " at (%.2f, %.2f)", alarm.where().x(), alarm.where().y());
  line += where;
  return line + ": " + alarm.message();
}

// --- worker ------------------------------------------------------------------

class SinkSet::Worker {
 public:
  Worker(std::string id, std::string kind, std::unique_ptr<AlarmOutput> output,
         std::size_t capacity, std::vector<std::string> rules)
      : id_(std::move(id)),
        kind_(std::move(kind)),
        output_(std::move(output)),
        capacity_(capacity),
        rules_(rules.begin(), rules.end()),
        thread_([this] { run(); }) {}

  ~Worker() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    output_->cancel();
    thread_.join();
    dropped_ += queue_.size();
  }

  bool accepts(const std::string& rule_id) const { return rules_.empty() || rules_.count(rule_id); }

  void offer(const std::shared_ptr<const msg::Alarm>& alarm,
             const std::shared_ptr<const std::string>& json) {
    {
      std::lock_guard lock(mutex_);
      if (queue_.size() >= capacity_) {
        ++dropped_;
        return;
      }
      queue_.push_back({alarm, json});
    }
    wake_.notify_one();
  }

  SinkCounters counters() const {
    std::lock_guard lock(mutex_);
    return {id_, kind_, sent_, failed_, dropped_, output_->retries(), queue_.size()};
  }

  bool waitIdle(std::chrono::steady_clock::time_point deadline) const {
    std::unique_lock lock(mutex_);
    return idle_.wait_until(lock, deadline, [&] { return queue_.empty() && !busy_; });
  }

 private:
  struct Item {
    std::shared_ptr<const msg::Alarm> alarm;
    std::shared_ptr<const std::string> json;
  };

  void run() {
    // A hook that exits before reading its input would raise SIGPIPE on
    // this thread; keep it blocked here (outputs handle EPIPE themselves).
    sigset_t pipe;
    sigemptyset(&pipe);
    sigaddset(&pipe, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe, nullptr);
    std::unique_lock lock(mutex_);
    while (true) {
      wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      Item item = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
      lock.unlock();
      bool ok = false;
      try {
        ok = output_->deliver(*item.alarm, *item.json);
      } catch (const std::exception&) {
        ok = false;  // e.g. an injected log writer that throws: a failed delivery
      }
      lock.lock();
      busy_ = false;
      ++(ok ? sent_ : failed_);
      idle_.notify_all();
    }
  }

  const std::string id_;
  const std::string kind_;
  std::unique_ptr<AlarmOutput> output_;
  const std::size_t capacity_;
  const std::set<std::string> rules_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  mutable std::condition_variable idle_;
  std::deque<Item> queue_;
  bool busy_ = false;
  bool stop_ = false;
  std::uint64_t sent_ = 0;
  std::uint64_t failed_ = 0;
  std::uint64_t dropped_ = 0;
  std::thread thread_;  // last: starts once everything above exists
};

// --- set ---------------------------------------------------------------------

SinkSet::SinkSet() = default;
SinkSet::~SinkSet() = default;

void SinkSet::add(std::string id, std::string kind, std::unique_ptr<AlarmOutput> output,
                  std::size_t queue_size, std::vector<std::string> rules) {
  workers_.push_back(std::make_unique<Worker>(std::move(id), std::move(kind), std::move(output),
                                              queue_size, std::move(rules)));
}

void SinkSet::publish(const msg::Alarm& alarm) {
  std::shared_ptr<const msg::Alarm> shared;
  std::shared_ptr<const std::string> json;
  for (auto& w : workers_) {
    if (!w->accepts(alarm.rule_id())) continue;
    if (!shared) {
      shared = std::make_shared<const msg::Alarm>(alarm);
      json = std::make_shared<const std::string>(alarmJson(alarm));
    }
    w->offer(shared, json);
  }
}

void SinkSet::publish(const std::vector<msg::Alarm>& alarms) {
  for (const msg::Alarm& a : alarms) publish(a);
}

std::vector<SinkCounters> SinkSet::counters() const {
  std::vector<SinkCounters> out;
  for (const auto& w : workers_) out.push_back(w->counters());
  return out;
}

bool SinkSet::waitIdle(std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (const auto& w : workers_) {
    if (!w->waitIdle(deadline)) return false;
  }
  return true;
}

std::size_t SinkSet::size() const { return workers_.size(); }

// --- log and JSON lines ----------------------------------------------------------

namespace {

class LogOutput final : public AlarmOutput {
 public:
  explicit LogOutput(std::function<void(const msg::Alarm&, const std::string&)> writer)
      : writer_(std::move(writer)) {}
  bool deliver(const msg::Alarm& alarm, const std::string&) override {
    writer_(alarm, alarmLogLine(alarm));
    return true;
  }

 private:
  std::function<void(const msg::Alarm&, const std::string&)> writer_;
};

// Appends and flushes one line per alarm. When the file is moved away or
// deleted (log rotation), the next alarm opens a new one at the path.
// One alarm per line, appended with one write() and synced (fdatasync)
// before it counts as sent: a crash right after leaves it on disk. A write
// that could not finish (a full disk, a file size limit) is cut back to
// where it began, so no half line stays for the next one to be glued to,
// and counts as failed. A file rotated away (renamed or removed) is opened
// again under its name.
class JsonlOutput final : public AlarmOutput {
 public:
  JsonlOutput(std::string path, int fd) : path_(std::move(path)), fd_(fd) { remember(); }
  ~JsonlOutput() override {
    if (fd_ >= 0) ::close(fd_);
  }
  bool deliver(const msg::Alarm&, const std::string& json) override {
    struct stat now {};
    if (fd_ < 0 || stat(path_.c_str(), &now) != 0 || now.st_ino != ino_ || now.st_dev != dev_) {
      if (fd_ >= 0) ::close(fd_);
      fd_ = openForAppend(path_);
      if (fd_ < 0) return false;
      remember();
    }
    line_.assign(json);
    line_.push_back('\n');
    std::size_t done = 0;
    while (done < line_.size()) {
      const ssize_t n = ::write(fd_, line_.data() + done, line_.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        // Not all of it: back to the line's start (O_APPEND wrote its part
        // at the end, so the line began `done` bytes before the end).
        struct stat now_size {};
        if (done > 0 && fstat(fd_, &now_size) == 0)
          (void)::ftruncate(fd_, now_size.st_size - static_cast<off_t>(done));
        return false;
      }
      done += static_cast<std::size_t>(n);
    }
    return ::fdatasync(fd_) == 0;
  }

  static int openForAppend(const std::string& path) {
    return ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  }

 private:
  void remember() {
    struct stat st {};
    if (fstat(fd_, &st) == 0) {
      ino_ = st.st_ino;
      dev_ = st.st_dev;
    }
  }

  const std::string path_;
  int fd_;
  std::string line_;
  ino_t ino_ = 0;
  dev_t dev_ = 0;
};

}  // namespace

std::unique_ptr<AlarmOutput> makeLogOutput(
    std::function<void(const msg::Alarm&, const std::string&)> writer) {
  return std::make_unique<LogOutput>(std::move(writer));
}

std::unique_ptr<AlarmOutput> makeJsonlOutput(const std::string& path, std::string* error) {
  if (path.empty()) {
    *error = "path: a JSON-lines sink needs a file";
    return nullptr;
  }
  const int fd = JsonlOutput::openForAppend(path);
  if (fd < 0) {
    *error = "path: cannot open '" + path + "' for appending: " + std::strerror(errno);
    return nullptr;
  }
  return std::make_unique<JsonlOutput>(path, fd);
}

SinkSetOrErrors SinkSet::create(const google::protobuf::RepeatedPtrField<config::Sink>& sinks,
                                const SinkEnvironment& env) {
  SinkSetOrErrors result;
  auto set = std::make_unique<SinkSet>();
  std::set<std::string> ids;
  for (int i = 0; i < sinks.size(); ++i) {
    const config::Sink& s = sinks.Get(i);
    const std::string field = "sinks[" + std::to_string(i) + "]";
    std::string kind;
    std::string error;
    std::unique_ptr<AlarmOutput> output;
    switch (s.kind_case()) {
      case config::Sink::kLog:
        kind = "log";
        if (env.log) {
          output = makeLogOutput(env.log);
        } else {
          error = "log: no log writer given";
        }
        break;
      case config::Sink::kJsonl:
        kind = "jsonl";
        output = makeJsonlOutput(
            env.resolve_path ? env.resolve_path(s.jsonl().path()) : s.jsonl().path(), &error);
        break;
      case config::Sink::kWebhook:
        kind = "webhook";
        output = makeWebhookOutput(s.webhook(), &error);
        break;
      case config::Sink::kMqtt:
        kind = "mqtt";
        output = makeMqttOutput(s.mqtt(), &error);
        break;
      case config::Sink::kCommand:
        kind = "command";
        output = makeCommandOutput(s.command(), &error);
        break;
      case config::Sink::KIND_NOT_SET:
        error = "a sink needs one of log, jsonl, webhook, mqtt, command";
        break;
    }
    if (s.queue_size() == 0) {
      result.errors.push_back(field + ".queue_size: must be > 0");
    }
    const std::string id = s.id().empty() ? kind + "#" + std::to_string(i) : s.id();
    if (!ids.insert(id).second) result.errors.push_back(field + ".id: duplicate sink id '" + id + "'");
    if (!output) {
      result.errors.push_back(field + (kind.empty() ? "" : "." + kind) + ": " + error);
      continue;
    }
    if (result.errors.empty()) {
      set->add(id, kind, std::move(output), s.queue_size(),
               std::vector<std::string>(s.rules().begin(), s.rules().end()));
    }
  }
  if (result.errors.empty()) result.sinks = std::move(set);
  return result;
}

}  // namespace panoptes::alarm
