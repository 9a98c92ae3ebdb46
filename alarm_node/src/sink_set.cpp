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
#include <optional>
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

std::string idempotencyKey(const msg::Alarm& alarm) {
  std::string key = alarm.alarm_id() + "/" + msg::AlarmState_Name(alarm.state());
  if (alarm.state() == msg::UPDATED) key += "/" + std::to_string(alarm.update_count());
  return key;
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

// --- queues -------------------------------------------------------------------

namespace {

// Where a sink's alarms wait for its worker: an outbox on disk or a bounded
// queue in memory. Thread-safe: offer() comes from publish(), the rest
// from the worker (and counters() from the status).
class SinkQueue {
 public:
  struct Item {
    std::uint64_t seq = 0;
    std::shared_ptr<const msg::Alarm> alarm;
  };
  virtual ~SinkQueue() = default;
  virtual void offer(const std::vector<std::shared_ptr<const msg::Alarm>>& alarms) = 0;
  virtual std::optional<Item> front() = 0;  // the oldest still waiting
  virtual void done(std::uint64_t seq) = 0;  // delivered or given up on
  virtual bool empty() const = 0;
  virtual void fill(SinkCounters& c) const = 0;
  virtual void shutdown() {}  // the worker has stopped
};

class MemoryQueue final : public SinkQueue {
 public:
  explicit MemoryQueue(std::size_t capacity) : capacity_(capacity) {}
  void offer(const std::vector<std::shared_ptr<const msg::Alarm>>& alarms) override {
    std::lock_guard lock(mutex_);
    for (const auto& a : alarms) {
      if (items_.size() >= capacity_) {
        ++dropped_;
        continue;
      }
      items_.push_back({next_++, a});
    }
  }
  std::optional<Item> front() override {
    std::lock_guard lock(mutex_);
    if (items_.empty()) return std::nullopt;
    return items_.front();
  }
  void done(std::uint64_t seq) override {
    std::lock_guard lock(mutex_);
    while (!items_.empty() && items_.front().seq <= seq) items_.pop_front();
  }
  bool empty() const override {
    std::lock_guard lock(mutex_);
    return items_.empty();
  }
  void fill(SinkCounters& c) const override {
    std::lock_guard lock(mutex_);
    c.dropped = dropped_;
    c.queue_depth = items_.size();
  }
  void shutdown() override {
    std::lock_guard lock(mutex_);
    dropped_ += items_.size();
    items_.clear();
  }

 private:
  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::deque<Item> items_;
  std::uint64_t next_ = 1;
  std::uint64_t dropped_ = 0;
};

// Alarms as serialized msg::Alarm records of an Outbox.
class OutboxQueue final : public SinkQueue {
 public:
  explicit OutboxQueue(std::unique_ptr<Outbox> outbox) : outbox_(std::move(outbox)) {}
  void offer(const std::vector<std::shared_ptr<const msg::Alarm>>& alarms) override {
    std::vector<std::string> records(alarms.size());
    std::vector<std::string_view> views;
    for (std::size_t i = 0; i < alarms.size(); ++i) {
      alarms[i]->SerializeToString(&records[i]);
      views.push_back(records[i]);
    }
    outbox_->append(views);  // a failure is logged and counted by the outbox
  }
  std::optional<Item> front() override {
    for (;;) {
      auto e = outbox_->front();
      if (!e) return std::nullopt;
      auto a = std::make_shared<msg::Alarm>();
      if (a->ParseFromString(e->payload)) return Item{e->seq, std::move(a)};
      // Its CRC held, so it was written like this: not an alarm (another
      // program's file?). Skipped, counted as corrupt.
      ++unreadable_;
      outbox_->ack(e->seq);
    }
  }
  void done(std::uint64_t seq) override { outbox_->ack(seq); }
  bool empty() const override { return outbox_->empty(); }
  void fill(SinkCounters& c) const override {
    const OutboxStats st = outbox_->stats();
    c.dropped = st.dropped_full + st.dropped_write;
    c.expired = st.expired;
    c.corrupt = st.corrupt + unreadable_;
    c.queue_depth = st.pending;
    c.outbox_bytes = st.bytes;
    c.replayed = st.replayed;
  }

 private:
  std::unique_ptr<Outbox> outbox_;
  std::atomic<std::uint64_t> unreadable_{0};
};

}  // namespace

// --- worker ------------------------------------------------------------------

class SinkSet::Worker {
 public:
  Worker(std::string id, std::string kind, std::unique_ptr<AlarmOutput> output, Options options)
      : id_(std::move(id)),
        kind_(std::move(kind)),
        output_(std::move(output)),
        queue_(options.outbox ? std::unique_ptr<SinkQueue>(std::make_unique<OutboxQueue>(std::move(options.outbox)))
                              : std::make_unique<MemoryQueue>(options.queue_size)),
        rules_(options.rules.begin(), options.rules.end()),
        retry_s_(options.retry_s),
        retry_max_s_(std::max(options.retry_s, options.retry_max_s)),
        problem_(std::move(options.problem)) {
    output_->onReady([this] {
      {
        std::lock_guard lock(mutex_);
        ready_ = true;
      }
      wake_.notify_all();
    });
    thread_ = std::thread([this] { run(); });
  }

  ~Worker() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    output_->cancel();
    thread_.join();
    queue_->shutdown();
  }

  bool accepts(const std::string& rule_id) const { return rules_.empty() || rules_.count(rule_id); }

  void offer(const std::vector<std::shared_ptr<const msg::Alarm>>& alarms) {
    queue_->offer(alarms);
    {
      std::lock_guard lock(mutex_);
      queued_ = true;
    }
    wake_.notify_all();
  }

  SinkCounters counters() const {
    SinkCounters c;
    queue_->fill(c);
    std::lock_guard lock(mutex_);
    c.id = id_;
    c.kind = kind_;
    c.sent = sent_;
    c.failed = failed_;
    c.retries = retries_;
    c.retrying = retrying_;
    return c;
  }

  bool waitIdle(std::chrono::steady_clock::time_point deadline) const {
    std::unique_lock lock(mutex_);
    return idle_.wait_until(lock, deadline, [&] { return !busy_ && queue_->empty(); });
  }

 private:
  void run() {
    // A hook that exits before reading its input would raise SIGPIPE on
    // this thread; keep it blocked here (outputs handle EPIPE themselves).
    sigset_t pipe;
    sigemptyset(&pipe);
    sigaddset(&pipe, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe, nullptr);
    double wait_s = retry_s_;
    std::unique_lock lock(mutex_);
    while (!stop_) {
      queued_ = false;
      lock.unlock();
      std::optional<SinkQueue::Item> item = queue_->front();
      lock.lock();
      if (!item) {
        idle_.notify_all();
        wake_.wait(lock, [&] { return stop_ || queued_; });
        continue;
      }
      busy_ = true;
      lock.unlock();
      Delivery result = Delivery::Retry;
      try {
        result = output_->deliver(*item->alarm, alarmJson(*item->alarm));
      } catch (const std::exception& e) {
        // e.g. an injected log writer that throws: refused
        result = Delivery::Rejected;
      }
      if (result == Delivery::Rejected && problem_) {
        problem_("sink " + id_ + ": alarm " + item->alarm->idempotency_key() + " refused, not sent again");
      }
      lock.lock();
      busy_ = false;
      if (result != Delivery::Retry) {
        ++(result == Delivery::Sent ? sent_ : failed_);
        if (retrying_ && problem_) problem_("sink " + id_ + ": delivering again");
        retrying_ = false;
        wait_s = retry_s_;
        lock.unlock();
        queue_->done(item->seq);
        lock.lock();
        idle_.notify_all();
        continue;
      }
      // The receiver is down or slow: the same alarm again after a wait
      // (doubled each time up to the ceiling), unless the receiver says it
      // is back first. The others wait in the queue.
      ++retries_;
      if (!retrying_ && problem_) {
        problem_("sink " + id_ + ": cannot deliver (" + item->alarm->idempotency_key() +
                 "); trying again every " + std::to_string(retry_s_) + " .. " + std::to_string(retry_max_s_) +
                 " s, alarms wait in the " + (dynamic_cast<OutboxQueue*>(queue_.get()) ? "outbox" : "queue"));
      }
      retrying_ = true;
      ready_ = false;
      idle_.notify_all();
      wake_.wait_for(lock, std::chrono::duration<double>(wait_s), [&] { return stop_ || ready_; });
      wait_s = ready_ ? retry_s_ : std::min(wait_s * 2, retry_max_s_);
    }
  }

  const std::string id_;
  const std::string kind_;
  std::unique_ptr<AlarmOutput> output_;
  std::unique_ptr<SinkQueue> queue_;
  const std::set<std::string> rules_;
  const double retry_s_;
  const double retry_max_s_;
  const std::function<void(const std::string&)> problem_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  mutable std::condition_variable idle_;
  bool busy_ = false;
  bool stop_ = false;
  bool queued_ = false;   // offer() since the worker last looked
  bool ready_ = false;    // the output says its receiver is back
  bool retrying_ = false;
  std::uint64_t sent_ = 0;
  std::uint64_t failed_ = 0;
  std::uint64_t retries_ = 0;
  std::thread thread_;  // started last, in the constructor's body
};

// --- set ---------------------------------------------------------------------

SinkSet::SinkSet() = default;
SinkSet::~SinkSet() = default;

void SinkSet::add(std::string id, std::string kind, std::unique_ptr<AlarmOutput> output, Options options) {
  workers_.push_back(
      std::make_unique<Worker>(std::move(id), std::move(kind), std::move(output), std::move(options)));
}

void SinkSet::publish(const msg::Alarm& alarm) { publish(std::vector<msg::Alarm>{alarm}); }

void SinkSet::publish(const std::vector<msg::Alarm>& alarms) {
  std::vector<std::shared_ptr<const msg::Alarm>> keyed;
  for (const msg::Alarm& a : alarms) {
    auto k = std::make_shared<msg::Alarm>(a);
    k->set_idempotency_key(idempotencyKey(a));
    keyed.push_back(std::move(k));
  }
  // One offer per sink per step: an outbox syncs once for all of them.
  std::vector<std::shared_ptr<const msg::Alarm>> mine;
  for (auto& w : workers_) {
    mine.clear();
    for (const auto& a : keyed)
      if (w->accepts(a->rule_id())) mine.push_back(a);
    if (!mine.empty()) w->offer(mine);
  }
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
  Delivery deliver(const msg::Alarm& alarm, const std::string&) override {
    writer_(alarm, alarmLogLine(alarm));
    return Delivery::Sent;
  }

 private:
  std::function<void(const msg::Alarm&, const std::string&)> writer_;
};

// One alarm per line, appended with one write() and synced (fdatasync)
// before it counts as sent: a crash right after leaves it on disk. A write
// that could not finish (a full disk, a file size limit) is cut back to
// where it began, so no half line stays for the next one to be glued to,
// and is tried again (from the outbox). A file rotated away (renamed or removed) is opened
// again under its name.
class JsonlOutput final : public AlarmOutput {
 public:
  JsonlOutput(std::string path, int fd) : path_(std::move(path)), fd_(fd) { remember(); }
  ~JsonlOutput() override {
    if (fd_ >= 0) ::close(fd_);
  }
  Delivery deliver(const msg::Alarm&, const std::string& json) override {
    struct stat now {};
    if (fd_ < 0 || stat(path_.c_str(), &now) != 0 || now.st_ino != ino_ || now.st_dev != dev_) {
      if (fd_ >= 0) ::close(fd_);
      fd_ = openForAppend(path_);
      if (fd_ < 0) return Delivery::Retry;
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
        return Delivery::Retry;
      }
      done += static_cast<std::size_t>(n);
    }
    return ::fdatasync(fd_) == 0 ? Delivery::Sent : Delivery::Retry;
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

namespace {

std::string hostName() {
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) != 0 || !name[0]) return "host";
  return name;
}

std::filesystem::path outboxDir(const config::Sink& s, const std::string& id, const SinkEnvironment& env) {
  const std::filesystem::path dir = s.outbox().dir();
  if (dir.is_absolute()) return dir;
  return env.data_dir / (dir.empty() ? std::filesystem::path("outbox") / id : dir);
}

// A file named in a sink's config, as it is to be opened.
std::string resolve(const SinkEnvironment& env, const std::string& path) {
  return env.resolve_path ? env.resolve_path(path) : path;
}
void resolveFiles(const SinkEnvironment& env, config::TlsClient* tls) {
  if (!tls->ca_file().empty()) tls->set_ca_file(resolve(env, tls->ca_file()));
  if (!tls->certificate_file().empty()) tls->set_certificate_file(resolve(env, tls->certificate_file()));
  if (!tls->key_file().empty()) tls->set_key_file(resolve(env, tls->key_file()));
}

}  // namespace

SinkSetOrErrors SinkSet::create(const google::protobuf::RepeatedPtrField<config::Sink>& sinks,
                                const SinkEnvironment& env) {
  SinkSetOrErrors result;
  auto set = std::make_unique<SinkSet>();
  std::set<std::string> ids;
  std::set<std::filesystem::path> dirs;
  for (int i = 0; i < sinks.size(); ++i) {
    const config::Sink& s = sinks.Get(i);
    const std::string field = "sinks[" + std::to_string(i) + "]";
    std::string kind;
    std::string error;
    std::unique_ptr<AlarmOutput> output;
    const std::string id_or_index = s.id().empty() ? std::to_string(i) : s.id();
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
            resolve(env, s.jsonl().path()), &error);
        break;
      case config::Sink::kWebhook: {
        kind = "webhook";
        config::WebhookSink webhook = s.webhook();
        if (webhook.has_tls()) resolveFiles(env, webhook.mutable_tls());
        if (!webhook.auth_header_file().empty()) webhook.set_auth_header_file(resolve(env, webhook.auth_header_file()));
        if (!webhook.hmac_secret_file().empty()) webhook.set_hmac_secret_file(resolve(env, webhook.hmac_secret_file()));
        std::vector<std::string> warnings;
        output = makeWebhookOutput(webhook, &error, &warnings);
        for (const auto& w : warnings) result.warnings.push_back(field + ".webhook." + w);
        if (s.webhook().has_retries() || s.webhook().has_backoff_s()) {
          result.warnings.push_back(field + ".webhook: retries and backoff_s are no longer used: the outbox "
                                    "tries again until delivered (outbox.retry_s, outbox.retry_max_s)");
        }
        break;
      }
      case config::Sink::kMqtt: {
        kind = "mqtt";
        config::MqttSink mqtt = s.mqtt();
        if (mqtt.client_id().empty()) mqtt.set_client_id("panoptes-" + hostName() + "-" + id_or_index);
        if (mqtt.has_tls()) resolveFiles(env, mqtt.mutable_tls());
        if (!mqtt.password_file().empty()) mqtt.set_password_file(resolve(env, mqtt.password_file()));
        std::vector<std::string> warnings;
        output = makeMqttOutput(mqtt, &error, &warnings, env.problem);
        for (const auto& w : warnings) result.warnings.push_back(field + ".mqtt." + w);
        break;
      }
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
    Options options;
    options.rules.assign(s.rules().begin(), s.rules().end());
    options.queue_size = s.queue_size();
    options.problem = env.problem;
    const config::SinkOutbox& ob = s.outbox();
    options.retry_s = ob.retry_s();
    options.retry_max_s = ob.retry_max_s();
    if (!(ob.retry_s() > 0) || ob.retry_max_s() < ob.retry_s()) {
      result.errors.push_back(field + ".outbox.retry_s: must be > 0 and at most retry_max_s");
      continue;
    }
    if (kind != "log") {
      if (env.data_dir.empty() && !std::filesystem::path(ob.dir()).is_absolute()) {
        result.errors.push_back(field + ".outbox.dir: no data folder to put the outbox in");
        continue;
      }
      const std::filesystem::path dir = outboxDir(s, id, env).lexically_normal();
      if (!dirs.insert(dir).second) {
        result.errors.push_back(field + ".outbox.dir: '" + dir.string() + "' is another sink's outbox too");
        continue;
      }
      if (!result.errors.empty()) continue;  // nothing opened once the config is bad
      OutboxOptions o;
      o.dir = dir;
      o.max_bytes = ob.max_bytes();
      o.max_age_s = ob.max_age_s();
      o.log = env.problem;
      std::string why;
      options.outbox = Outbox::open(std::move(o), &why);
      if (!options.outbox) {
        result.errors.push_back(field + ".outbox: " + why);
        continue;
      }
    }
    if (result.errors.empty()) set->add(id, kind, std::move(output), std::move(options));
  }
  if (result.errors.empty()) result.sinks = std::move(set);
  return result;
}

}  // namespace panoptes::alarm
