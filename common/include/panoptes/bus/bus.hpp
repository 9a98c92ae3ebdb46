#pragma once
// The project's bus API. Node code sees only this: a Participant opened for
// a vendor chosen at run time, and typed Publisher<Msg> / Subscriber<Msg>
// over a protobuf message bound to a Topic. Fast DDS and Cyclone DDS types
// never leave common/src/bus.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "panoptes/bus/topics.hpp"

namespace panoptes::bus {

enum class Vendor : std::uint8_t { FastDds, CycloneDds };

std::string_view vendorName(Vendor v);               // "fastdds", "cyclonedds"
std::optional<Vendor> parseVendor(std::string_view s);  // accepts "fastdds"/"fast", "cyclonedds"/"cyclone"
// The vendor from the PANOPTES_DDS environment variable, or `fallback`.
// Throws std::invalid_argument naming the variable when its value is unknown.
Vendor vendorFromEnv(Vendor fallback);

struct ParticipantOptions {
  Vendor vendor = Vendor::CycloneDds;
  std::uint32_t domain_id = 0;
  // Vendor XML profile (Fast DDS profiles XML / Cyclone config XML). Empty:
  // PANOPTES_FASTDDS_PROFILE / PANOPTES_CYCLONEDDS_PROFILE if set, else the
  // built-in loopback profile (deploy/dds/*-loopback.xml, compiled in).
  std::string profile_file;
  // DDS partition isolating this deployment (or test); "" = default.
  std::string partition;
  std::string name = "panoptes";   // participant name, for tools
};

// A sample as the backend delivers it: the Envelope, payload not yet parsed.
struct RawSample {
  std::string_view key;
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;     // capture time
  std::int64_t sent_ns = 0;      // publisher's send time
  std::int64_t receive_ns = 0;   // our wall clock at delivery
  std::span<const std::uint8_t> payload;
};
using RawCallback = std::function<void(const RawSample&)>;

class RawWriter {
 public:
  virtual ~RawWriter() = default;
  // False when the middleware refused the sample (logged by the backend).
  virtual bool write(std::string_view key, std::uint64_t seq, std::int64_t stamp_ns,
                     std::int64_t sent_ns, std::span<const std::uint8_t> payload) = 0;
  // Number of matched readers (for waiting on discovery).
  virtual int matchedReaders() const = 0;
  // Waits up to `timeout` until every reliable reader acknowledged what was
  // written; true when they all did. Used before a writer goes away so its
  // last words (a STOPPING status, a final alarm) are not lost.
  virtual bool flush(std::chrono::milliseconds timeout) = 0;
};

class RawReader {
 public:
  virtual ~RawReader() = default;
  virtual int matchedWriters() const = 0;
};

struct DiscoveredTopic {
  std::string name;
  std::string type;
  int writers = 0;
  int readers = 0;
};

class Participant {
 public:
  virtual ~Participant() = default;
  // Throws std::runtime_error with a clear message when the vendor refuses
  // (bad profile file, domain id out of range, ...).
  static std::unique_ptr<Participant> open(const ParticipantOptions& options);

  virtual Vendor vendor() const = 0;
  virtual const ParticipantOptions& options() const = 0;
  virtual std::unique_ptr<RawWriter> createWriter(Topic topic) = 0;
  // The callback runs on a middleware thread; keep it short.
  virtual std::unique_ptr<RawReader> createReader(Topic topic, RawCallback callback) = 0;
  // Endpoints seen on the domain (remote and local), by topic name.
  virtual std::vector<DiscoveredTopic> discoveredTopics() = 0;
};

}  // namespace panoptes::bus
