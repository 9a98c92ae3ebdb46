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
  // DDS partition isolating this deployment (or test); "" = default. No
  // '/' and no wildcard characters (* ? [ ] \): channels are partitions
  // under it (see Channels), and a pattern would match other deployments.
  std::string partition;
  std::string name = "panoptes";   // participant name, for tools
  // DDS-Security (docs/security.md, "DDS-Security"): absolute paths of the
  // participant's PEM files and signed (S/MIME) XML documents. All empty:
  // no security; otherwise every one is needed. Authentication PKI-DH,
  // access control by permissions, AES-GCM-GMAC; works between participants
  // of one vendor (Fast DDS and Cyclone DDS do not complete the handshake
  // with each other in the Debian 12 versions).
  struct Security {
    std::string identity_ca, certificate, private_key;  // PEM
    std::string permissions_ca;                          // PEM
    std::string governance, permissions;                 // signed XML (.p7s)
    bool enabled() const { return !certificate.empty(); }
    // The files of a folder from deploy/security/provision.sh: the site's
    // CAs and governance in `site_dir`, the participant's certificate, key
    // and permissions in `identity_dir` (site_dir/<node id>).
    static Security provisioned(const std::string& site_dir, const std::string& identity_dir) {
      return {site_dir + "/identity_ca.pem",     identity_dir + "/cert.pem", identity_dir + "/key.pem",
              site_dir + "/permissions_ca.pem", site_dir + "/governance.p7s", identity_dir + "/permissions.p7s"};
    }
  };
  Security security;
};

// A sample as the backend delivers it: the Envelope, payload not yet parsed.
struct RawSample {
  std::string_view key;
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;     // capture time
  std::int64_t sent_ns = 0;      // publisher's send time
  std::int64_t receive_ns = 0;   // our wall clock at delivery
  // The writer that sent it (a number stable per writer): sequences are
  // per writer, so two writers under one key (an injector, a restarted
  // node beside its old writer) are not taken for gaps.
  std::uint64_t writer = 0;
  std::span<const std::uint8_t> payload;
};
using RawCallback = std::function<void(const RawSample&)>;

// A sample to write, one of a burst (RawWriter::writeMany).
struct OutSample {
  std::string_view key;
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;
  std::int64_t sent_ns = 0;
  std::span<const std::uint8_t> payload;
};

class RawWriter {
 public:
  virtual ~RawWriter() = default;
  // False when the middleware refused the sample (logged by the backend).
  // The sample is on its way when this returns: nothing waits for a flush.
  virtual bool write(std::string_view key, std::uint64_t seq, std::int64_t stamp_ns,
                     std::int64_t sent_ns, std::span<const std::uint8_t> payload) = 0;
  // A burst: the samples in order, each as write() would (a refused one is
  // logged and the rest still go), but the middleware may pack them into
  // as few datagrams as fit (Cyclone DDS: one flush after the last, so 100
  // small samples take a handful of datagrams instead of 100). On their way
  // when this returns. Returns how many were accepted. The default writes
  // them one by one.
  virtual std::size_t writeMany(std::span<const OutSample> samples) {
    std::size_t ok = 0;
    for (const auto& s : samples) ok += write(s.key, s.seq, s.stamp_ns, s.sent_ns, s.payload) ? 1 : 0;
    return ok;
  }
  // Ends the instance `key`: unregisters it, disposed (autodispose), so the writer
  // keeps nothing of it and a reader that joins later (transient-local)
  // receives nothing of it. Readers already matched get a notice without
  // data, which the bus does not deliver (Subscriber skips it). False when
  // the middleware refused (logged by the backend). Call it after the
  // instance's last sample was acknowledged (flush()): with keep-last 1 the
  // dispose replaces that sample in the writer's history, and a reader that
  // had not received it yet would never get it.
  virtual bool dispose(std::string_view key) = 0;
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

// Channels split a topic so that a reader gets only the part it asks for,
// filtered by DDS before anything is sent: the frames of each camera go on
// the camera's channel, and a tracker listens to its camera's channel only.
// A channel is a DDS partition under the deployment's,
// "<partition>/<topic>/<channel>" ("demo-42/frames/cam1"; without a
// deployment partition "frames/cam1"), so it works across vendors on the
// wire. A writer publishes on one channel or on none (the deployment's
// partition itself, as every topic but frames does); a reader listens to
// none (the default), to a list, or to all of them: the pattern
// "<partition>/<topic>/*" plus the deployment's partition, so tools see
// every writer of the topic in their deployment and none of another's.
class Channels {
 public:
  Channels() = default;  // none: the deployment's partition only
  // Throws std::invalid_argument when a name is empty or has '/' or a
  // wildcard character, or when the list is empty.
  static Channels one(std::string name);
  static Channels of(std::vector<std::string> names);
  static Channels all();

  bool none() const { return !all_ && names_.empty(); }
  bool isAll() const { return all_; }
  const std::vector<std::string>& names() const { return names_; }  // sorted, unique

 private:
  bool all_ = false;
  std::vector<std::string> names_;
};

// "" when `name` may be a channel (or, with what = "partition", a
// deployment partition), else why not.
std::string checkChannelName(std::string_view name, std::string_view what = "channel");

// The DDS partitions a writer on `channel` ("" = none) or a reader on
// `channels` of `topic` uses in a deployment with partition `deployment`.
// An empty list is DDS's default partition.
std::vector<std::string> writerPartitions(std::string_view deployment, Topic topic, std::string_view channel);
std::vector<std::string> readerPartitions(std::string_view deployment, Topic topic, const Channels& channels);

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
  // A writer on `channel` of the topic ("" = no channel; see Channels).
  // Throws std::invalid_argument for a bad channel name.
  virtual std::unique_ptr<RawWriter> createWriter(Topic topic, std::string_view channel) = 0;
  std::unique_ptr<RawWriter> createWriter(Topic topic) { return createWriter(topic, {}); }
  // A reader of `channels` of the topic. The callback runs on a middleware
  // thread; keep it short.
  virtual std::unique_ptr<RawReader> createReader(Topic topic, const Channels& channels, RawCallback callback) = 0;
  std::unique_ptr<RawReader> createReader(Topic topic, RawCallback callback) {
    return createReader(topic, Channels(), std::move(callback));
  }
  // Endpoints seen on the domain (remote and local), by topic name.
  virtual std::vector<DiscoveredTopic> discoveredTopics() = 0;
};

}  // namespace panoptes::bus
