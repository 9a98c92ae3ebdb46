#pragma once
// Where alarms go: the log, a JSON-lines file, an HTTP webhook, MQTT and a
// command hook (config::Sink in rules.proto), all at once. Each sink has its
// own worker thread and a bounded queue, so a slow or failing sink never
// delays the rules or the other sinks: publish() only enqueues, and what a
// full queue cannot take is dropped and counted.
//
//   alarm::SinkEnvironment env;
//   env.log = [](const msg::Alarm&, const std::string& line) { spdlog::warn("{}", line); };
//   env.resolve_path = [&](const std::string& p) { return loaded.resolve(p).string(); };
//   auto made = alarm::SinkSet::create(site.sinks(), env);   // made.errors if !made.ok()
//   made.sinks->publish(engine.step(...));
//   status: made.sinks->counters()
//   at exit: made.sinks->waitIdle(2s); then destroy (cancels what is left).
// JSON is protobuf's mapping with proto field names: int64 fields (times)
// are strings, bytes (snapshot_jpeg) base64.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "panoptes/alarm.pb.h"
#include "panoptes/config/rules.pb.h"

namespace panoptes::alarm {

// The alarm as one line of JSON (protobuf JSON mapping, proto field names).
std::string alarmJson(const msg::Alarm& alarm);
// The alarm as one line for a human (the log sink).
std::string alarmLogLine(const msg::Alarm& alarm);

// Counters of one sink, for the node's status.
struct SinkCounters {
  std::string id;              // the sink's id, or "<kind>#<index>" if it has none
  std::string kind;            // "log", "jsonl", "webhook", "mqtt", "command"
  std::uint64_t sent = 0;      // delivered
  std::uint64_t failed = 0;    // given up on (after the sink's retries)
  std::uint64_t dropped = 0;   // not taken: queue full, or still queued at shutdown
  std::uint64_t retries = 0;   // extra attempts (webhook)
  std::size_t queue_depth = 0; // waiting now
};

// One way out. deliver() runs on the sink's worker thread, may block within
// the sink's own timeouts and returns whether the alarm was delivered.
// cancel() comes from another thread at shutdown and makes a blocked
// deliver() return soon.
class AlarmOutput {
 public:
  virtual ~AlarmOutput() = default;
  virtual bool deliver(const msg::Alarm& alarm, const std::string& json) = 0;
  virtual void cancel() {}
  virtual std::uint64_t retries() const { return 0; }
};

struct SinkEnvironment {
  // Writer of the log sink (the node passes its logger); required if a log
  // sink is configured.
  std::function<void(const msg::Alarm&, const std::string& line)> log;
  // Resolves a configured file path (the node: LoadedSite::resolve); empty:
  // paths are used as they are.
  std::function<std::string(const std::string&)> resolve_path;
};

class SinkSet;
struct SinkSetOrErrors {
  std::unique_ptr<SinkSet> sinks;
  std::vector<std::string> errors;  // "sinks[1].webhook.url: ..."
  bool ok() const { return sinks != nullptr; }
};

class SinkSet {
 public:
  static SinkSetOrErrors create(const google::protobuf::RepeatedPtrField<config::Sink>& sinks,
                                const SinkEnvironment& env);
  SinkSet();
  // Stops every worker: a delivery in progress is cancelled, what is still
  // queued is counted as dropped. Call waitIdle() first to drain.
  ~SinkSet();
  SinkSet(const SinkSet&) = delete;
  SinkSet& operator=(const SinkSet&) = delete;

  // Adds an output with its own worker and queue (create() uses this).
  void add(std::string id, std::string kind, std::unique_ptr<AlarmOutput> output,
           std::size_t queue_size, std::vector<std::string> rules = {});

  // Never blocks on a sink: enqueues to every sink whose rule filter
  // accepts the alarm.
  void publish(const msg::Alarm& alarm);
  void publish(const std::vector<msg::Alarm>& alarms);

  std::vector<SinkCounters> counters() const;
  // Waits until every queue is empty and nothing is being delivered; false
  // on timeout.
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
std::unique_ptr<AlarmOutput> makeWebhookOutput(const config::WebhookSink& config,
                                               std::string* error);
std::unique_ptr<AlarmOutput> makeMqttOutput(const config::MqttSink& config, std::string* error);
std::unique_ptr<AlarmOutput> makeCommandOutput(const config::CommandSink& config,
                                               std::string* error);

}  // namespace panoptes::alarm
