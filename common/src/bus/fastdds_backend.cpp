// Fast DDS 2.9 backend. Fast DDS types stay in this file.
#include <atomic>
#include <initializer_list>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <spdlog/spdlog.h>

#include "backend.hpp"
#include "envelope.h"
#include "fastdds_envelope_type.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::bus::detail {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;

namespace {

Duration_t seconds(double s) {
  if (s <= 0) return eprosima::fastrtps::c_TimeInfinite;
  return Duration_t(s);
}

template <class Qos>
void applyCommon(Qos& q, const TopicSpec& s) {
  q.reliability().kind = s.reliability == Reliability::Reliable ? dds::RELIABLE_RELIABILITY_QOS : dds::BEST_EFFORT_RELIABILITY_QOS;
  if (s.reliability == Reliability::Reliable) q.reliability().max_blocking_time = seconds(s.max_blocking_s);
  q.durability().kind = s.durability == Durability::TransientLocal ? dds::TRANSIENT_LOCAL_DURABILITY_QOS : dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = s.depth;
  q.resource_limits().max_samples_per_instance = s.depth;
  q.resource_limits().max_instances = 0;  // unlimited
  q.resource_limits().max_samples = 0;
  q.liveliness().kind = dds::AUTOMATIC_LIVELINESS_QOS;
  q.liveliness().lease_duration = seconds(s.liveliness_lease_s);
  if (s.liveliness_lease_s > 0) q.liveliness().announcement_period = Duration_t(s.liveliness_lease_s / 3);
  // Payloads are unbounded; grow the preallocated buffers as needed.
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
}

std::mutex& profilesMutex() {
  static std::mutex m;
  return m;
}

class FastParticipant;

class FastWriter final : public RawWriter, private dds::DataWriterListener {
 public:
  FastWriter(dds::Publisher* pub, dds::Topic* topic, const TopicSpec& s) : pub_(pub) {
    dds::DataWriterQos q = pub->get_default_datawriter_qos();
    applyCommon(q, s);
    // A Cyclone DDS reader acknowledges only when a heartbeat asks, and
    // Fast DDS asks every 3 s by default: flush() towards a Cyclone reader
    // took 3.0 s (BusPair.LateAlarmSubscriberGetsOnlyActiveAlarmsAfterAClear),
    // and the alarm node disposes a cleared alarm once its clear is
    // acknowledged. For the transient-local topics (alarms, notes: a few
    // samples a second) a heartbeat every 100 ms while something is not
    // acknowledged.
    if (s.reliability == Reliability::Reliable && s.durability == Durability::TransientLocal)
      q.reliable_writer_qos().times.heartbeatPeriod = Duration_t(0.1);
    writer_ = pub->create_datawriter(topic, q, this, dds::StatusMask::publication_matched());
    if (!writer_) throw std::runtime_error("Fast DDS refused a writer on " + std::string(s.name));
    name_ = s.name;
  }
  ~FastWriter() override {
    writer_->set_listener(nullptr);
    pub_->delete_datawriter(writer_);
  }
  bool write(std::string_view key, std::uint64_t seq, std::int64_t stamp_ns, std::int64_t sent_ns,
             std::span<const std::uint8_t> payload) override {
    std::lock_guard lock(mutex_);
    env_.key(std::string(key));
    env_.seq(seq);
    env_.stamp_ns(stamp_ns);
    env_.sent_ns(sent_ns);
    env_.payload().assign(payload.begin(), payload.end());
    if (writer_->write(&env_)) return true;
    if (std::uint64_t more = 0; failures_.shouldLog(&more))
      spdlog::warn("Fast DDS write on {} failed (key '{}', {} bytes){}", name_, key, payload.size(),
                   more ? fmt::format(" ({} more failed in the last second)", more) : std::string());
    return false;
  }
  bool dispose(std::string_view key) override {
    std::lock_guard lock(mutex_);
    env_.key(std::string(key));
    env_.seq(0);
    env_.payload().clear();
    // Unregistered with autodispose (the default writer_data_lifecycle): one
    // message, disposed and unregistered, and the instance leaves the
    // writer's history, so a late joiner gets nothing of it. (Fast DDS 2.9
    // sends it with the key's MD5 hash only, which a Cyclone DDS reader
    // cannot map back to a key: it drops the notice with a trace line, and
    // its late joiners still get nothing; docs/dds.md.)
    const auto rc = writer_->unregister_instance(&env_, dds::HANDLE_NIL);
    if (rc == ReturnCode_t::RETCODE_OK) return true;
    if (std::uint64_t more = 0; failures_.shouldLog(&more))
      spdlog::warn("Fast DDS unregister on {} failed (key '{}', code {}){}", name_, key, rc(),
                   more ? fmt::format(" ({} more failed in the last second)", more) : std::string());
    return false;
  }
  int matchedReaders() const override { return matched_.load(); }
  bool flush(std::chrono::milliseconds timeout) override {
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
    const eprosima::fastrtps::Duration_t d(static_cast<std::int32_t>(ns / 1000000000),
                                           static_cast<std::uint32_t>(ns % 1000000000));
    return writer_->wait_for_acknowledgments(d) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }

 private:
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& st) override {
    matched_ = st.current_count;
  }
  dds::Publisher* pub_;
  dds::DataWriter* writer_ = nullptr;
  std::string name_;
  std::mutex mutex_;
  WriteFailureLog failures_;
  panoptes::wire::Envelope env_;
  std::atomic<int> matched_{0};
};

class FastReader final : public RawReader, private dds::DataReaderListener {
 public:
  FastReader(dds::Subscriber* sub, dds::Topic* topic, const TopicSpec& s, RawCallback cb)
      : sub_(sub), cb_(std::move(cb)) {
    dds::DataReaderQos q = sub->get_default_datareader_qos();
    applyCommon(q, s);
    reader_ = sub->create_datareader(topic, q, this,
                                     dds::StatusMask::data_available() << dds::StatusMask::subscription_matched());
    if (!reader_) throw std::runtime_error("Fast DDS refused a reader on " + std::string(s.name));
  }
  ~FastReader() override {
    reader_->set_listener(nullptr);
    std::lock_guard lock(mutex_);  // wait for a callback in progress
    sub_->delete_datareader(reader_);
  }
  int matchedWriters() const override { return matched_.load(); }

 private:
  void on_data_available(dds::DataReader* r) override {
    std::lock_guard lock(mutex_);
    dds::SampleInfo info;
    while (r->take_next_sample(&env_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      RawSample s;
      s.key = env_.key();
      s.seq = env_.seq();
      s.stamp_ns = env_.stamp_ns();
      s.sent_ns = env_.sent_ns();
      s.receive_ns = panoptes::wallNs();
      std::uint64_t h = 1469598103934665603ull;  // FNV-1a over the writer's 16-byte handle
      for (std::size_t i = 0; i < 16; ++i) h = (h ^ info.publication_handle.value[i]) * 1099511628211ull;
      s.writer = h;
      s.payload = std::span<const std::uint8_t>(env_.payload().data(), env_.payload().size());
      cb_(s);
    }
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& st) override {
    matched_ = st.current_count;
  }
  dds::Subscriber* sub_;
  dds::DataReader* reader_ = nullptr;
  RawCallback cb_;
  std::mutex mutex_;
  panoptes::wire::Envelope env_;
  std::atomic<int> matched_{0};
};

class FastParticipant final : public Participant, private dds::DomainParticipantListener {
 public:
  explicit FastParticipant(const ParticipantOptions& o) : options_(o) {
    auto* factory = dds::DomainParticipantFactory::get_instance();
    std::string origin;
    const std::string xml = profileXml(o, &origin);
    {
      // The factory keeps profiles by name for the process: load each text once.
      std::lock_guard lock(profilesMutex());
      static std::set<std::string> loaded;
      if (!loaded.count(xml)) {
        if (factory->load_XML_profiles_string(xml.c_str(), xml.size()) != ReturnCode_t::RETCODE_OK)
          throw std::runtime_error("Fast DDS could not load the profile from " + origin);
        loaded.insert(xml);
      }
    }
    const dds::StatusMask mask = dds::StatusMask::none();
    if (o.security.enabled()) {
      dds::DomainParticipantQos qos;
      if (factory->get_participant_qos_from_profile("panoptes", qos) != ReturnCode_t::RETCODE_OK)
        throw std::runtime_error("Fast DDS has no participant profile 'panoptes' in " + origin);
      auto& props = qos.properties().properties();
      // Fast DDS 2.9 takes file:///abs/path (not file:/abs/path).
      const auto file = [](const std::string& p) { return "file://" + p; };
      for (const auto& [k, v] : std::initializer_list<std::pair<const char*, std::string>>{
               {"dds.sec.auth.plugin", "builtin.PKI-DH"},
               {"dds.sec.auth.builtin.PKI-DH.identity_ca", file(o.security.identity_ca)},
               {"dds.sec.auth.builtin.PKI-DH.identity_certificate", file(o.security.certificate)},
               {"dds.sec.auth.builtin.PKI-DH.private_key", file(o.security.private_key)},
               {"dds.sec.access.plugin", "builtin.Access-Permissions"},
               {"dds.sec.access.builtin.Access-Permissions.permissions_ca", file(o.security.permissions_ca)},
               {"dds.sec.access.builtin.Access-Permissions.governance", file(o.security.governance)},
               {"dds.sec.access.builtin.Access-Permissions.permissions", file(o.security.permissions)},
               {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"}})
        props.emplace_back(k, v);
      participant_ = factory->create_participant(o.domain_id, qos, this, mask);
      if (!participant_)
        throw std::runtime_error("Fast DDS could not create a secure participant on domain " +
                                 std::to_string(o.domain_id) + " (certificate " + o.security.certificate +
                                 ", permissions " + o.security.permissions +
                                 "): a file missing, expired, not signed by its CA, or not matching the others");
    } else {
      participant_ = factory->create_participant_with_profile(o.domain_id, "panoptes", this, mask);
    }
    if (!participant_)
      throw std::runtime_error("Fast DDS could not create a participant on domain " + std::to_string(o.domain_id) +
                               " with profile 'panoptes' from " + origin);
    type_ = dds::TypeSupport(new EnvelopeType());
    if (type_.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
      throw std::runtime_error("Fast DDS could not register the envelope type");
    }
    spdlog::debug("Fast DDS participant on domain {} ({})", o.domain_id, origin);
  }

  ~FastParticipant() override {
    participant_->set_listener(nullptr);
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }

  Vendor vendor() const override { return Vendor::FastDds; }
  const ParticipantOptions& options() const override { return options_; }

  using Participant::createReader;
  using Participant::createWriter;
  std::unique_ptr<RawWriter> createWriter(Topic t, std::string_view channel) override {
    const TopicSpec& s = spec(t);
    return std::make_unique<FastWriter>(publisherFor(writerPartitions(options_.partition, t, channel)), topic(s), s);
  }
  std::unique_ptr<RawReader> createReader(Topic t, const Channels& channels, RawCallback cb) override {
    const TopicSpec& s = spec(t);
    return std::make_unique<FastReader>(subscriberFor(readerPartitions(options_.partition, t, channels)), topic(s), s,
                                        std::move(cb));
  }

  std::vector<DiscoveredTopic> discoveredTopics() override {
    std::lock_guard lock(mutex_);
    return summarizeEndpoints(endpoints_);
  }

 private:

  // Partition QoS is the publisher's and subscriber's: one of each per set
  // of partitions (a channel), made when first needed and kept.
  static std::string joined(const std::vector<std::string>& partitions) {
    std::string k;
    for (const auto& p : partitions) k += p + '\n';
    return k;
  }
  dds::Publisher* publisherFor(const std::vector<std::string>& partitions) {
    std::lock_guard lock(mutex_);
    dds::Publisher*& pub = publishers_[joined(partitions)];
    if (!pub) {
      dds::PublisherQos q = participant_->get_default_publisher_qos();
      for (const auto& p : partitions) q.partition().push_back(p.c_str());
      pub = participant_->create_publisher(q);
      if (!pub) throw std::runtime_error("Fast DDS refused a publisher in partition(s) " + describePartitions(partitions));
    }
    return pub;
  }
  dds::Subscriber* subscriberFor(const std::vector<std::string>& partitions) {
    std::lock_guard lock(mutex_);
    dds::Subscriber*& sub = subscribers_[joined(partitions)];
    if (!sub) {
      dds::SubscriberQos q = participant_->get_default_subscriber_qos();
      for (const auto& p : partitions) q.partition().push_back(p.c_str());
      sub = participant_->create_subscriber(q);
      if (!sub) throw std::runtime_error("Fast DDS refused a subscriber in partition(s) " + describePartitions(partitions));
    }
    return sub;
  }

  dds::Topic* topic(const TopicSpec& s) {
    std::lock_guard lock(mutex_);
    auto it = topics_.find(std::string(s.name));
    if (it != topics_.end()) return it->second;
    dds::Topic* t = participant_->create_topic(std::string(s.name), type_.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    if (!t) throw std::runtime_error("Fast DDS refused topic " + std::string(s.name));
    topics_.emplace(std::string(s.name), t);
    return t;
  }

  void on_publisher_discovery(dds::DomainParticipant*, eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    using S = eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
    std::ostringstream g;
    g << info.info.guid();
    std::lock_guard lock(mutex_);
    if (info.status == S::REMOVED_WRITER)
      endpoints_.erase(g.str());
    else
      endpoints_[g.str()] = {info.info.topicName().to_string(), info.info.typeName().to_string(), true};
  }
  void on_subscriber_discovery(dds::DomainParticipant*, eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
    using S = eprosima::fastrtps::rtps::ReaderDiscoveryInfo::DISCOVERY_STATUS;
    std::ostringstream g;
    g << info.info.guid();
    std::lock_guard lock(mutex_);
    if (info.status == S::REMOVED_READER)
      endpoints_.erase(g.str());
    else
      endpoints_[g.str()] = {info.info.topicName().to_string(), info.info.typeName().to_string(), false};
  }

  ParticipantOptions options_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::TypeSupport type_;
  std::mutex mutex_;
  std::map<std::string, dds::Publisher*> publishers_;    // by joined partitions
  std::map<std::string, dds::Subscriber*> subscribers_;
  std::map<std::string, dds::Topic*> topics_;
  std::map<std::string, DiscoveredEndpoint> endpoints_;
};

}  // namespace

std::unique_ptr<Participant> openFastDds(const ParticipantOptions& options) {
  return std::make_unique<FastParticipant>(options);
}

}  // namespace panoptes::bus::detail
