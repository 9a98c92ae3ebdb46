#pragma once
// Where alarms go: the log, a JSON-lines file, an HTTP webhook, MQTT and a
// command hook (config::Sink in rules.proto), all at once. Each sink has its
// own worker thread, so a slow or failing sink never delays the rules or
// the other sinks. Every kind but the log waits in an outbox on disk
// (outbox.hpp; config::SinkOutbox): publish() returns once the alarm is
// written and synced there, and the worker delivers the oldest first, at
// least once, trying the same alarm again (backoff up to a ceiling) while
// the receiver is down, and again after a restart of the node. The log
// sink has a bounded queue in memory: what a full queue cannot take is
// dropped and counted.
//
//   alarm::SinkEnvironment env;
//   env.log = [](const msg::Alarm&, const std::string& line) { spdlog::warn("{}", line); };
//   env.problem = [](const std::string& line) { spdlog::warn("{}", line); };
//   env.resolve_path = [&](const std::string& p) { return loaded.resolve(p).string(); };
//   env.data_dir = "/var/lib/panoptes";   // outboxes: <data_dir>/outbox/<sink id>
//   auto made = alarm::SinkSet::create(site.sinks(), env);   // made.errors if !made.ok()
//   made.sinks->publish(engine.step(...));
//   status: made.sinks->counters()
//   at exit: made.sinks->waitIdle(2s); then destroy (cancels a delivery in
//   progress; what is in an outbox stays there for the next start).
// JSON is protobuf's mapping with proto field names: int64 fields (times)
// are strings, bytes (snapshot_jpeg) base64. Every payload carries
// idempotency_key (idempotencyKey()).

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "panoptes/alarm.pb.h"
#include "panoptes/alarm/outbox.hpp"
#include "panoptes/config/rules.pb.h"

namespace panoptes::alarm {

// The alarm as one line of JSON (protobuf JSON mapping, proto field names).
std::string alarmJson(const msg::Alarm& alarm);
// The alarm as one line for a human (the log sink).
std::string alarmLogLine(const msg::Alarm& alarm);
// "<alarm_id>/<STATE>", and "/<update_count>" for UPDATED: the same alarm
// state always gets the same key, two states never share one.
std::string idempotencyKey(const msg::Alarm& alarm);

// Counters of one sink, for the node's status.
struct SinkCounters {
  std::string id;              // the sink's id, or "<kind>#<index>" if it has none
  std::string kind;            // "log", "jsonl", "webhook", "mqtt", "command"
  std::uint64_t sent = 0;      // delivered
  std::uint64_t failed = 0;    // refused by the receiver (not tried again)
  std::uint64_t dropped = 0;   // not taken (queue or outbox full, outbox write failed), or
                               // a log queue's alarms at shutdown
  std::uint64_t expired = 0;   // waited longer than outbox.max_age_s
  std::uint64_t corrupt = 0;   // outbox records that did not read back
  std::uint64_t retries = 0;   // attempts that failed and were tried again
  std::size_t queue_depth = 0; // waiting now (memory or outbox)
  std::uint64_t outbox_bytes = 0;  // size of the outbox on disk
  std::uint64_t replayed = 0;  // found in the outbox at start (from before a restart)
  bool retrying = false;       // the last attempt failed: the receiver seems down
};

// What one delivery attempt came to.
enum class Delivery {
  Sent,      // delivered
  Retry,     // not now (unreachable, timeout, busy): the same alarm again later
  Rejected,  // refused for good (a 4xx, a hook that says no): not tried again
};

// One way out. deliver() runs on the sink's worker thread, may block within
// the sink's own timeouts. cancel() comes from another thread at shutdown
// and makes a blocked deliver() return soon. An output that can tell when
// its receiver is back (MQTT: connected) calls the function given to
// onReady(), which ends the worker's wait before the next attempt.
class AlarmOutput {
 public:
  virtual ~AlarmOutput() = default;
  virtual Delivery deliver(const msg::Alarm& alarm, const std::string& json) = 0;
  virtual void cancel() {}
  virtual void onReady(std::function<void()>) {}
};

struct SinkEnvironment {
  // Writer of the log sink (the node passes its logger); required if a log
  // sink is configured.
  std::function<void(const msg::Alarm&, const std::string& line)> log;
  // Resolves a configured file path (the node: LoadedSite::resolve); empty:
  // paths are used as they are.
  std::function<std::string(const std::string&)> resolve_path;
  // Where problems of the sinks are told (an outbox cut back, full or
  // failing; an alarm refused by its receiver); empty: nowhere.
  std::function<void(const std::string&)> problem;
  // The node's data folder: outboxes go to <data_dir>/outbox/<sink id>, and
  // a relative outbox.dir is taken from here. Required when a sink other
  // than log is configured.
  std::filesystem::path data_dir;
};

class SinkSet;
struct SinkSetOrErrors {
  std::unique_ptr<SinkSet> sinks;
  std::vector<std::string> errors;  // "sinks[1].webhook.url: ..."
  std::vector<std::string> warnings;  // settings that no longer do anything, secret files others may read
  bool ok() const { return sinks != nullptr; }
};

class SinkSet {
 public:
  static SinkSetOrErrors create(const google::protobuf::RepeatedPtrField<config::Sink>& sinks,
                                const SinkEnvironment& env);
  SinkSet();
  // Stops every worker: a delivery in progress is cancelled; what waits in
  // an outbox stays there (delivered after the next start), what waits in
  // a memory queue is counted as dropped. Call waitIdle() first to drain.
  ~SinkSet();
  SinkSet(const SinkSet&) = delete;
  SinkSet& operator=(const SinkSet&) = delete;

  // How a sink's worker waits and retries (create() fills it from the config).
  struct Options {
    std::vector<std::string> rules;  // only these rule ids (empty: all)
    std::size_t queue_size = 256;    // no outbox: the memory queue's bound
    std::unique_ptr<Outbox> outbox;  // null: a queue in memory
    double retry_s = 0.5;
    double retry_max_s = 30;
    std::function<void(const std::string&)> problem;
  };
  // Adds an output with its own worker (create() uses this).
  void add(std::string id, std::string kind, std::unique_ptr<AlarmOutput> output, Options options);

  // Never waits for a receiver: hands the alarms to every sink whose rule
  // filter accepts them (into its outbox, written and synced, or its
  // memory queue).
  void publish(const msg::Alarm& alarm);
  void publish(const std::vector<msg::Alarm>& alarms);

  std::vector<SinkCounters> counters() const;
  // Waits until every queue and outbox is empty and nothing is being
  // delivered; false on timeout.
  bool waitIdle(std::chrono::milliseconds timeout) const;
  std::size_t size() const;

 private:
  class Worker;
  std::vector<std::unique_ptr<Worker>> workers_;
};

// The outputs behind each config kind, usable on their own; nullptr and a
// message in `error` when the config is unusable.
std::unique_ptr<AlarmOutput> makeLogOutput(
    std::function<void(const msg::Alarm&, const std::string&)> writer);
std::unique_ptr<AlarmOutput> makeJsonlOutput(const std::string& path, std::string* error);
// Paths in `config` as they are to be opened (SinkSet::create resolves
// them); secrets are read from their files here, and `warnings` told of a
// secret file others may read.
std::unique_ptr<AlarmOutput> makeWebhookOutput(const config::WebhookSink& config, std::string* error,
                                               std::vector<std::string>* warnings = nullptr);
// `problem`: told when the broker refuses the connection (once per reason).
std::unique_ptr<AlarmOutput> makeMqttOutput(const config::MqttSink& config, std::string* error,
                                            std::vector<std::string>* warnings = nullptr,
                                            std::function<void(const std::string&)> problem = {});
std::unique_ptr<AlarmOutput> makeCommandOutput(const config::CommandSink& config,
                                               std::string* error);

// The X-Panoptes-Signature of a webhook POST: "sha256=" and the hex
// HMAC-SHA256, keyed with `secret`, of `timestamp` + "." + `body`.
std::string webhookSignature(const std::string& secret, const std::string& timestamp, const std::string& body);

}  // namespace panoptes::alarm
