// Cyclone DDS 0.10 (C API) backend. Cyclone types stay in this file.
#include <atomic>
#include <cstring>
#include <initializer_list>
#include <map>
#include <mutex>
#include <stdexcept>
#include <vector>

#include <dds/dds.h>
#include <spdlog/spdlog.h>

#include "backend.hpp"
#include "envelope.h"
#include "panoptes/common/time.hpp"

namespace panoptes::bus::detail {

namespace {

dds_duration_t seconds(double s) { return s <= 0 ? DDS_INFINITY : static_cast<dds_duration_t>(s * 1e9); }

std::string err(dds_return_t rc) { return dds_strretcode(rc); }

// A domain is created with its config for the first participant on it and
// reused by the others (Cyclone allows one config per domain and process),
// and deleted with the last one: its threads must be gone before the
// process exits, or they run on while exit() tears down OpenSSL under
// them (a secured participant's receive thread decrypting a sample after
// OPENSSL_cleanup: SIGSEGV at exit, seen in the alarm node).
std::mutex& domainMutex() {
  static std::mutex m;
  return m;
}

struct DomainEntry {
  std::string xml;
  dds_entity_t handle = 0;  // 0: Cyclone had made it already (not ours to delete)
  int users = 0;
};

std::map<std::uint32_t, DomainEntry>& domains() {
  static std::map<std::uint32_t, DomainEntry> d;
  return d;
}

void acquireDomain(std::uint32_t domain, const std::string& xml, const std::string& origin) {
  std::lock_guard lock(domainMutex());
  auto it = domains().find(domain);
  if (it != domains().end()) {
    if (it->second.xml != xml)
      spdlog::warn("Cyclone DDS domain {} already configured in this process; ignoring {}", domain, origin);
    ++it->second.users;
    return;
  }
  const dds_entity_t d = dds_create_domain(static_cast<dds_domainid_t>(domain), xml.c_str());
  if (d < 0 && d != DDS_RETCODE_PRECONDITION_NOT_MET)
    throw std::runtime_error("Cyclone DDS could not create domain " + std::to_string(domain) + " with config from " +
                             origin + ": " + err(d));
  domains().emplace(domain, DomainEntry{xml, d > 0 ? d : 0, 1});
  // Writers hold what they write until they are flushed, and every
  // CycloneWriter flushes after each write, dispose and burst: one sample
  // goes at once as before, and a burst (writeMany) leaves in as few
  // datagrams as fit. (Cyclone 0.10 has the switch for every domain of the
  // process only, and each writer takes it when made; set for the domains
  // there are, so it is set again for each new one.)
  dds_write_set_batch(true);
}

void releaseDomain(std::uint32_t domain) {
  std::lock_guard lock(domainMutex());
  auto it = domains().find(domain);
  if (it == domains().end() || --it->second.users > 0) return;
  if (it->second.handle > 0) dds_delete(it->second.handle);
  domains().erase(it);
}

dds_qos_t* makeQos(const TopicSpec& s) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, s.reliability == Reliability::Reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       seconds(s.max_blocking_s > 0 ? s.max_blocking_s : 0.1));
  dds_qset_durability(q, s.durability == Durability::TransientLocal ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, s.depth);
  dds_qset_resource_limits(q, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, s.depth);
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, seconds(s.liveliness_lease_s));
  return q;
}

struct QosGuard {
  dds_qos_t* q;
  ~QosGuard() { dds_delete_qos(q); }
};

class CycloneWriter final : public RawWriter {
 public:
  CycloneWriter(dds_entity_t pub, dds_entity_t topic, const TopicSpec& s) : name_(s.name) {
    QosGuard q{makeQos(s)};
    writer_ = dds_create_writer(pub, topic, q.q, nullptr);
    if (writer_ < 0) throw std::runtime_error("Cyclone DDS refused a writer on " + name_ + ": " + err(writer_));
  }
  ~CycloneWriter() override { dds_delete(writer_); }

  bool write(std::string_view key, std::uint64_t seq, std::int64_t stamp_ns, std::int64_t sent_ns,
             std::span<const std::uint8_t> payload) override {
    std::lock_guard lock(mutex_);
    const bool ok = writeHeld({key, seq, stamp_ns, sent_ns, payload});
    dds_write_flush(writer_);
    return ok;
  }
  std::size_t writeMany(std::span<const OutSample> samples) override {
    std::lock_guard lock(mutex_);
    std::size_t ok = 0;
    for (const auto& s : samples) ok += writeHeld(s) ? 1 : 0;
    dds_write_flush(writer_);
    return ok;
  }
  bool dispose(std::string_view key) override {
    std::lock_guard lock(mutex_);
    key_.assign(key);
    panoptes_wire_Envelope s{};  // only the key counts
    s.key = key_.data();
    // Unregistered with autodispose (the default writer data lifecycle): one
    // message, disposed and unregistered, and Cyclone drops the instance from
    // a transient-local writer's cache, so a late joiner gets nothing of it.
    const dds_return_t rc = dds_unregister_instance(writer_, &s);
    dds_write_flush(writer_);
    if (rc == DDS_RETCODE_OK) return true;
    if (std::uint64_t more = 0; failures_.shouldLog(&more))
      spdlog::warn("Cyclone DDS unregister on {} failed (key '{}'): {}{}", name_, key, err(rc),
                   more ? fmt::format(" ({} more failed in the last second)", more) : std::string());
    return false;
  }
  bool flush(std::chrono::milliseconds timeout) override {
    return dds_wait_for_acks(writer_, DDS_MSECS(timeout.count())) == DDS_RETCODE_OK;
  }
  int matchedReaders() const override {
    dds_publication_matched_status_t st{};
    return dds_get_publication_matched_status(writer_, &st) == DDS_RETCODE_OK ? static_cast<int>(st.current_count) : 0;
  }

 private:
  // Writes one sample into the writer's pending datagram (sent at the next
  // flush, or when it is full). Under mutex_.
  bool writeHeld(const OutSample& o) {
    key_.assign(o.key);
    panoptes_wire_Envelope s{};
    s.key = key_.data();
    s.seq = o.seq;
    s.stamp_ns = o.stamp_ns;
    s.sent_ns = o.sent_ns;
    // Cyclone serialises from our buffer; no copy into the sample.
    s.payload._buffer = const_cast<std::uint8_t*>(o.payload.data());
    s.payload._length = static_cast<std::uint32_t>(o.payload.size());
    s.payload._maximum = s.payload._length;
    s.payload._release = false;
    const dds_return_t rc = dds_write(writer_, &s);
    if (rc == DDS_RETCODE_OK) return true;
    if (std::uint64_t more = 0; failures_.shouldLog(&more))
      spdlog::warn("Cyclone DDS write on {} failed (key '{}', {} bytes): {}{}", name_, o.key, o.payload.size(), err(rc),
                   more ? fmt::format(" ({} more failed in the last second)", more) : std::string());
    return false;
  }

  std::string name_;
  dds_entity_t writer_ = 0;
  std::mutex mutex_;
  WriteFailureLog failures_;
  std::string key_;
};

class CycloneReader final : public RawReader {
 public:
  CycloneReader(dds_entity_t sub, dds_entity_t topic, const TopicSpec& s, RawCallback cb)
      : name_(s.name), cb_(std::move(cb)) {
    QosGuard q{makeQos(s)};
    dds_listener_t* l = dds_create_listener(this);
    dds_lset_data_available(l, &CycloneReader::onData);
    reader_ = dds_create_reader(sub, topic, q.q, l);
    dds_delete_listener(l);
    if (reader_ < 0) throw std::runtime_error("Cyclone DDS refused a reader on " + name_ + ": " + err(reader_));
  }
  ~CycloneReader() override {
    // Remove the listener first: dds_set_listener waits for a callback in
    // progress, so none runs once it returns.
    dds_set_listener(reader_, nullptr);
    dds_delete(reader_);
    for (auto& e : samples_) dds_sample_free(&e, &panoptes_wire_Envelope_desc, DDS_FREE_CONTENTS);
  }
  int matchedWriters() const override {
    dds_subscription_matched_status_t st{};
    return dds_get_subscription_matched_status(reader_, &st) == DDS_RETCODE_OK ? static_cast<int>(st.current_count) : 0;
  }

 private:
  static void onData(dds_entity_t reader, void* arg) { static_cast<CycloneReader*>(arg)->drain(reader); }

  // Takes into samples of our own, which Cyclone fills again and again:
  // their key and payload buffers are reused from one take to the next. (A
  // loan, dds_take into null pointers, has every key and payload allocated
  // and freed again per sample: a third of the receive thread in a 100 B
  // flood.) A payload buffer larger than kKeepBytes is freed after its
  // callback, so a reader of frames holds no batch of frames between them.
  void drain(dds_entity_t reader) {
    std::lock_guard lock(drain_mutex_);  // (Cyclone calls one listener of a reader at a time already)
    for (;;) {
      void* ptrs[kBatch];
      for (int i = 0; i < kBatch; ++i) ptrs[i] = &samples_[i];
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader, ptrs, infos, kBatch, kBatch);
      if (n <= 0) return;
      const std::int64_t now = panoptes::wallNs();
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const panoptes_wire_Envelope& e = samples_[i];
        RawSample s;
        s.key = e.key ? std::string_view(e.key) : std::string_view();
        s.seq = e.seq;
        s.stamp_ns = e.stamp_ns;
        s.sent_ns = e.sent_ns;
        s.receive_ns = now;
        s.writer = infos[i].publication_handle;
        s.payload = std::span<const std::uint8_t>(e.payload._buffer, e.payload._length);
        cb_(s);
      }
      for (int i = 0; i < n; ++i) {
        auto& p = samples_[i].payload;
        if (p._maximum <= kKeepBytes) continue;
        if (p._release) dds_free(p._buffer);
        p = {};
      }
      if (n < kBatch) return;
    }
  }

  static constexpr int kBatch = 16;
  static constexpr std::uint32_t kKeepBytes = 64 * 1024;
  std::string name_;
  RawCallback cb_;
  dds_entity_t reader_ = 0;
  std::mutex drain_mutex_;
  panoptes_wire_Envelope samples_[kBatch] = {};
};

class CycloneParticipant final : public Participant {
 public:
  explicit CycloneParticipant(const ParticipantOptions& o) : options_(o) {
    std::string origin;
    const std::string xml = profileXml(o, &origin);
    acquireDomain(o.domain_id, xml, origin);
    dds_qos_t* qos = nullptr;
    if (o.security.enabled()) {
      // The security plugins and their files as participant properties
      // (Cyclone takes file:/abs/path).
      qos = dds_create_qos();
      const auto file = [](const std::string& p) { return "file:" + p; };
      for (const auto& [k, v] : std::initializer_list<std::pair<const char*, std::string>>{
               {"dds.sec.auth.library.path", "dds_security_auth"},
               {"dds.sec.auth.library.init", "init_authentication"},
               {"dds.sec.auth.library.finalize", "finalize_authentication"},
               {"dds.sec.crypto.library.path", "dds_security_crypto"},
               {"dds.sec.crypto.library.init", "init_crypto"},
               {"dds.sec.crypto.library.finalize", "finalize_crypto"},
               {"dds.sec.access.library.path", "dds_security_ac"},
               {"dds.sec.access.library.init", "init_access_control"},
               {"dds.sec.access.library.finalize", "finalize_access_control"},
               {"dds.sec.auth.identity_ca", file(o.security.identity_ca)},
               {"dds.sec.auth.identity_certificate", file(o.security.certificate)},
               {"dds.sec.auth.private_key", file(o.security.private_key)},
               {"dds.sec.access.permissions_ca", file(o.security.permissions_ca)},
               {"dds.sec.access.governance", file(o.security.governance)},
               {"dds.sec.access.permissions", file(o.security.permissions)}})
        dds_qset_prop(qos, k, v.c_str());
    }
    participant_ = dds_create_participant(static_cast<dds_domainid_t>(o.domain_id), qos, nullptr);
    if (qos) dds_delete_qos(qos);
    if (participant_ < 0) releaseDomain(o.domain_id);
    if (participant_ < 0)
      throw std::runtime_error("Cyclone DDS could not create a " + std::string(o.security.enabled() ? "secure " : "") +
                               "participant on domain " + std::to_string(o.domain_id) + " (config from " + origin +
                               (o.security.enabled() ? "; certificate " + o.security.certificate : std::string()) +
                               "): " + err(participant_));
    pubs_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
    subs_ = dds_create_reader(participant_, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
    spdlog::debug("Cyclone DDS participant on domain {} ({})", o.domain_id, origin);
  }
  ~CycloneParticipant() override {
    dds_delete(participant_);
    releaseDomain(options_.domain_id);
  }

  Vendor vendor() const override { return Vendor::CycloneDds; }
  const ParticipantOptions& options() const override { return options_; }

  using Participant::createReader;
  using Participant::createWriter;
  std::unique_ptr<RawWriter> createWriter(Topic t, std::string_view channel) override {
    const TopicSpec& s = spec(t);
    return std::make_unique<CycloneWriter>(entityFor(publishers_, writerPartitions(options_.partition, t, channel), true),
                                           topic(s), s);
  }
  std::unique_ptr<RawReader> createReader(Topic t, const Channels& channels, RawCallback cb) override {
    const TopicSpec& s = spec(t);
    return std::make_unique<CycloneReader>(
        entityFor(subscribers_, readerPartitions(options_.partition, t, channels), false), topic(s), s, std::move(cb));
  }

  std::vector<DiscoveredTopic> discoveredTopics() override {
    std::lock_guard lock(mutex_);
    drainBuiltin(pubs_, true);
    drainBuiltin(subs_, false);
    return summarizeEndpoints(endpoints_);
  }

 private:

  // Partition QoS applies to publishers and subscribers in Cyclone, not to
  // writers and readers: one of each per set of partitions (a channel),
  // made when first needed and kept until the participant goes.
  dds_entity_t entityFor(std::map<std::string, dds_entity_t>& cache, const std::vector<std::string>& partitions,
                         bool publisher) {
    std::string key;
    for (const auto& p : partitions) key += p + '\n';
    std::lock_guard lock(mutex_);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
    QosGuard q{dds_create_qos()};
    if (!partitions.empty()) {
      std::vector<const char*> names;
      for (const auto& p : partitions) names.push_back(p.c_str());
      dds_qset_partition(q.q, static_cast<std::uint32_t>(names.size()), names.data());
    }
    const dds_entity_t e = publisher ? dds_create_publisher(participant_, q.q, nullptr)
                                     : dds_create_subscriber(participant_, q.q, nullptr);
    if (e < 0)
      throw std::runtime_error(std::string("Cyclone DDS refused a ") + (publisher ? "publisher" : "subscriber") +
                               " in " + describePartitions(partitions) + ": " + err(e));
    cache.emplace(key, e);
    return e;
  }

  dds_entity_t topic(const TopicSpec& s) {
    std::lock_guard lock(mutex_);
    auto it = topics_.find(std::string(s.name));
    if (it != topics_.end()) return it->second;
    const dds_entity_t t = dds_create_topic(participant_, &panoptes_wire_Envelope_desc, std::string(s.name).c_str(), nullptr, nullptr);
    if (t < 0) throw std::runtime_error("Cyclone DDS refused topic " + std::string(s.name) + ": " + err(t));
    topics_.emplace(std::string(s.name), t);
    return t;
  }

  void drainBuiltin(dds_entity_t reader, bool writer) {
    constexpr int kBatch = 32;
    for (;;) {
      void* samples[kBatch] = {nullptr};
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
      if (n <= 0) return;
      for (int i = 0; i < n; ++i) {
        const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
        std::string guid(reinterpret_cast<const char*>(e->key.v), sizeof e->key.v);
        if (infos[i].instance_state != DDS_IST_ALIVE) {
          endpoints_.erase(guid);
        } else if (infos[i].valid_data && !(e->topic_name && std::strncmp(e->topic_name, "DCPS", 4) == 0)) {
          // (Cyclone's own built-in readers, DCPSPublication and friends, are not listed.)
          endpoints_[guid] = {e->topic_name ? e->topic_name : "", e->type_name ? e->type_name : "", writer};
        }
      }
      dds_return_loan(reader, samples, n);
      if (n < kBatch) return;
    }
  }

  ParticipantOptions options_;
  dds_entity_t participant_ = 0, pubs_ = 0, subs_ = 0;
  std::mutex mutex_;
  std::map<std::string, dds_entity_t> publishers_, subscribers_;  // by joined partitions
  std::map<std::string, dds_entity_t> topics_;
  std::map<std::string, DiscoveredEndpoint> endpoints_;
};

}  // namespace

std::unique_ptr<Participant> openCycloneDds(const ParticipantOptions& options) {
  return std::make_unique<CycloneParticipant>(options);
}

}  // namespace panoptes::bus::detail
