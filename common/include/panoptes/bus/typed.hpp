#pragma once
// Typed publishers and subscribers over a protobuf message bound to a topic.
//
//   bus::Publisher<msg::Frame> pub(participant, bus::Topic::Frames, "cam1");  // cam1's channel
//   pub.publish(frame, frame.camera_id(), frame.capture_time_ns());
//
//   bus::Subscriber<msg::Frame> sub(participant, bus::Topic::Frames, {}, 64, bus::Channels::one("cam1"));
//   if (auto s = sub.wait(100ms)) use(s->msg, s->info);
//
// Frames go on per-camera channels (bus.hpp, Channels); every other topic
// uses none.
//
// A payload that does not parse, or parses but fails its topic's checks
// (checkPayload), is counted as malformed and logged; delivery goes on.

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <google/protobuf/message_lite.h>

#include "panoptes/bus/bus.hpp"
#include "panoptes/common/time.hpp"

namespace google::protobuf {
class Message;
}

namespace panoptes::bus {

// Semantic checks of a parsed payload (a Frame whose data size disagrees
// with width, height and encoding, a non-finite coordinate, ...). Returns ""
// when the message is fine, else what is wrong.
std::string checkPayload(const google::protobuf::Message& msg);
// One bad element drops itself, not its message: the tracks of a Tracks2D
// and the targets and camera timings of a Targets3D that checkPayload would refuse are
// removed (the others kept, in order). Returns how many, with the first
// one's reason in `first` ("track 2: a non-finite foot, ..."). A count
// past its bound is left for checkPayload to refuse the whole message.
int dropBadElements(google::protobuf::Message* msg, std::string* first = nullptr);

// An id that came from the bus (a key, a camera, node or alarm id): 1-128
// characters of A-Z a-z 0-9 _ . : / @ + -, so it cannot forge a log line,
// a path or a hook's argument. Every configured id (1-64 of A-Z a-z 0-9 _
// . -) is one, and so are the ids the nodes make of them.
bool plainId(std::string_view id);
// `s` with every byte outside printable ASCII (and the backslash) as \xHH:
// for logging what came from the network. At most `max_bytes` long: what
// does not fit is left out, never half an escape.
std::string printable(std::string_view s, std::size_t max_bytes = std::string::npos);

// Logs a malformed sample (rate-limited: the first few, then every 100th).
void reportMalformed(std::string_view topic, std::string_view key, std::uint64_t count,
                     std::string_view why);

std::int64_t wallNs();  // ns since the Unix epoch

// Elements a sample lost to dropBadElements.
struct Dropped {
  int count = 0;
  std::string first;  // the first one's reason
};

// What a Subscriber makes of a received sample before it is delivered: ""
// with `msg` parsed from the payload, its bad elements dropped (counted in
// `dropped`) and checked (checkPayload), else why the sample is malformed
// (a key that is not a plain id, a payload that does not parse as Msg, one
// that fails its checks). A function of its own so that it is fuzzed
// without DDS (tests/fuzz).
template <class Msg>
std::string decodePayload(const RawSample& raw, Msg* msg, Dropped* dropped = nullptr) {
  if (!raw.key.empty() && !plainId(raw.key)) return "the sample's key is not a plain id";
  if (!msg->ParseFromArray(raw.payload.data(), static_cast<int>(raw.payload.size())))
    return std::string("payload does not parse as ") + msg->GetTypeName();
  std::string first;
  const int n = dropBadElements(msg, &first);
  if (dropped) *dropped = {n, std::move(first)};
  return checkPayload(*msg);
}

struct SampleInfo {
  std::string key;
  std::uint64_t seq = 0;
  std::int64_t stamp_ns = 0;    // capture time (Envelope.stamp_ns)
  std::int64_t sent_ns = 0;     // publisher's send time
  std::int64_t receive_ns = 0;  // wall clock at delivery
  // Where a subscriber's time went before the sample reached its user
  // (steady clock): parsing and checking the payload, and the instant the
  // sample was queued or handed to the callback (a consumer's wait is its
  // pop time less this).
  std::int64_t parse_ns = 0;
  std::int64_t queued_steady_ns = 0;
  // The writer that sent it (RawSample::writer: a number stable per DDS
  // writer), so a consumer can tell two writers of one key apart.
  std::uint64_t writer = 0;
};

template <class Msg>
struct Sample {
  Msg msg;
  SampleInfo info;
};

struct SubscriberStats {
  std::uint64_t received = 0;    // samples delivered to the application
  std::uint64_t drops = 0;       // gaps in a key's sequence (per writer)
  std::uint64_t malformed = 0;   // payloads that did not parse or failed checks
  std::uint64_t overflow = 0;    // samples pushed out of a full wait queue (oldest first)
  std::uint64_t restarts = 0;    // a key's sequence went back (publisher restarted)
  std::uint64_t elements_dropped = 0;  // bad tracks or targets dropped from samples taken (dropBadElements)
  std::string last_malformed;          // why the last malformed one was refused (printable, <= 200 bytes)
};

// Counts sequence gaps per key and writer (RawSample::writer): what came
// before a writer's first sample seen here is not counted (it went out
// before discovery matched us). Bounded: a (key, writer) silent for
// forget_after_ns is forgotten (its next sample counts as a first), and at
// most max_entries are kept (the longest silent go first), so keys and
// writers that come and go (alarm ids, restarted nodes, a rogue writer
// inventing keys) cost no memory for ever. Not thread-safe; used under the
// subscriber's lock.
class SequenceTracker {
 public:
  static constexpr std::int64_t kForgetAfterNs = 120'000'000'000;  // 2 min
  static constexpr std::size_t kMaxEntries = 16384;
  explicit SequenceTracker(std::int64_t forget_after_ns = kForgetAfterNs, std::size_t max_entries = kMaxEntries)
      : forget_after_ns_(forget_after_ns), max_entries_(std::max<std::size_t>(1, max_entries)) {}
  // Returns how many samples were skipped before `seq` (0 when in order).
  // A sequence that goes back is a restart of the publisher, not a drop.
  // `now_ns`: a steady clock (default: this process's).
  std::uint64_t observe(std::string_view key, std::uint64_t writer, std::uint64_t seq, bool* restarted = nullptr,
                        std::int64_t now_ns = -1);
  void forget(std::string_view key);  // every writer of the key
  std::size_t size() const { return last_.size(); }

 private:
  struct Entry {
    std::uint64_t seq = 0;
    std::int64_t seen_ns = 0;
  };
  void prune(std::int64_t now_ns);
  std::int64_t forget_after_ns_;
  std::size_t max_entries_;
  std::int64_t next_prune_ns_ = 0;
  std::map<std::pair<std::string, std::uint64_t>, Entry> last_;
};

template <class Msg>
class Publisher {
 public:
  // On `channel` of the topic ("" = none). Throws std::invalid_argument
  // for a bad channel name.
  Publisher(Participant& participant, Topic topic, std::string_view channel = {})
      : topic_(topic), writer_(participant.createWriter(topic, channel)) {}

  // Publishes `msg` under instance `key` with capture time `stamp_ns`.
  // Sequence numbers are per key, from 1. False when the middleware refused.
  bool publish(const Msg& msg, std::string_view key, std::int64_t stamp_ns) {
    std::lock_guard lock(mutex_);
    const std::size_t size = msg.ByteSizeLong();
    buffer_.resize(size);
    if (size > 0 && !msg.SerializeToArray(buffer_.data(), static_cast<int>(size))) return false;
    auto [it, inserted] = seq_.try_emplace(std::string(key), 0);
    const std::uint64_t seq = ++it->second;
    const bool ok = writer_->write(key, seq, stamp_ns, wallNs(), buffer_);
    if (ok) ++published_;
    return ok;
  }

  // Publishes a burst in one go (RawWriter::writeMany: as few datagrams as
  // fit): each message of `msgs` under the key `key_of(msg)` gives, all
  // with capture time `stamp_ns`, in order. Returns how many the middleware
  // took (a message that does not serialise is not sent).
  template <class Range, class KeyOf>
  std::size_t publishMany(const Range& msgs, KeyOf key_of, std::int64_t stamp_ns) {
    std::lock_guard lock(mutex_);
    burst_.clear();
    burst_keys_.clear();
    burst_ends_.clear();
    buffer_.clear();
    for (const Msg& m : msgs) {
      const std::size_t at = buffer_.size(), size = m.ByteSizeLong();
      buffer_.resize(at + size);
      if (size > 0 && !m.SerializeToArray(buffer_.data() + at, static_cast<int>(size))) {
        buffer_.resize(at);
        continue;
      }
      burst_keys_.emplace_back(key_of(m));
      burst_ends_.push_back(buffer_.size());
    }
    const std::int64_t sent = wallNs();
    std::size_t begin = 0;
    for (std::size_t i = 0; i < burst_keys_.size(); ++i) {
      auto [it, inserted] = seq_.try_emplace(burst_keys_[i], 0);
      const std::size_t end = burst_ends_[i];
      burst_.push_back({burst_keys_[i], ++it->second, stamp_ns, sent,
                        std::span<const std::uint8_t>(buffer_.data() + begin, end - begin)});
      begin = end;
    }
    const std::size_t ok = burst_.empty() ? 0 : writer_->writeMany(burst_);
    published_ += ok;
    return ok;
  }

  // Ends instance `key` (RawWriter::dispose: after its last sample was
  // acknowledged, see flush()); its sequence is forgotten.
  bool dispose(std::string_view key) {
    std::lock_guard lock(mutex_);
    seq_.erase(std::string(key));
    return writer_->dispose(key);
  }

  std::uint64_t published() const { return published_.load(); }
  int matchedReaders() const { return writer_->matchedReaders(); }
  bool flush(std::chrono::milliseconds timeout) { return writer_->flush(timeout); }
  Topic topic() const { return topic_; }

 private:
  Topic topic_;
  std::unique_ptr<RawWriter> writer_;
  std::mutex mutex_;
  std::vector<std::uint8_t> buffer_;
  std::vector<OutSample> burst_;  // publishMany's, kept for their capacity
  std::vector<std::string> burst_keys_;
  std::vector<std::size_t> burst_ends_;
  std::unordered_map<std::string, std::uint64_t> seq_;
  std::atomic<std::uint64_t> published_{0};
};

template <class Msg>
class Subscriber {
 public:
  using Callback = std::function<void(Sample<Msg>&&)>;

  // With a callback, samples are handed to it on a middleware thread. Without
  // one, they queue (at most `queue_capacity`, the oldest pushed out and
  // counted as overflow) for wait()/take(). `channels`: which channels of
  // the topic to listen to (none by default; frames are on channels).
  Subscriber(Participant& participant, Topic topic, Callback callback = {},
             std::size_t queue_capacity = 64, const Channels& channels = {})
      : topic_(topic), callback_(std::move(callback)), capacity_(std::max<std::size_t>(1, queue_capacity)) {
    reader_ = participant.createReader(topic, channels, [this](const RawSample& raw) { onRaw(raw); });
  }

  ~Subscriber() { reader_.reset(); }  // stop deliveries before members go

  // Only samples of this key are parsed and delivered ("" = all). Others
  // are skipped before the payload is parsed (a tracker sees one camera).
  void setKeyFilter(std::string key) {
    std::lock_guard lock(mutex_);
    key_filter_ = std::move(key);
  }
  // A check of the node's own, after the bus's: a sample it refuses ("" =
  // taken, else why) is counted as malformed and reported like one, and
  // never queued nor handed on (a tracker's frames of another size than
  // its camera's take no room in its queue).
  using Check = std::function<std::string(const Msg&)>;
  void setCheck(Check check) {
    setWriterCheck([check = std::move(check)](const Msg& m, std::string_view, std::uint64_t) {
      return check ? check(m) : std::string();
    });
  }
  // The same, told the sample's key and writer number too (a frames
  // consumer pins each camera's channel to one writer: FrameGate). Called
  // on the middleware's threads, possibly several: its state needs its own
  // lock.
  using WriterCheck = std::function<std::string(const Msg&, std::string_view key, std::uint64_t writer)>;
  void setWriterCheck(WriterCheck check) {
    std::lock_guard lock(mutex_);
    check_ = std::make_shared<const WriterCheck>(std::move(check));
  }
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  // Waits up to `timeout` for a sample; nullopt on timeout.
  template <class Rep, class Period>
  std::optional<Sample<Msg>> wait(std::chrono::duration<Rep, Period> timeout) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, timeout, [&] { return !queue_.empty() || closed_; })) return std::nullopt;
    return popLocked();
  }
  std::optional<Sample<Msg>> take() {
    std::lock_guard lock(mutex_);
    return popLocked();
  }
  // Wakes every wait() (used on shutdown).
  void close() {
    { std::lock_guard lock(mutex_); closed_ = true; }
    cv_.notify_all();
  }

  SubscriberStats stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
  }
  // Samples queued for wait()/take() now.
  std::size_t queued() const {
    std::lock_guard lock(mutex_);
    return queue_.size();
  }
  int matchedWriters() const { return reader_->matchedWriters(); }
  Topic topic() const { return topic_; }

 private:
  std::optional<Sample<Msg>> popLocked() {
    if (queue_.empty()) return std::nullopt;
    Sample<Msg> s = std::move(queue_.front());
    queue_.pop_front();
    return s;
  }

  void onRaw(const RawSample& raw) {
    std::shared_ptr<const WriterCheck> check;
    {
      std::lock_guard lock(mutex_);
      if (!key_filter_.empty() && raw.key != key_filter_) return;
      check = check_;
    }
    const std::int64_t parse_start = panoptes::steadyNs();
    Sample<Msg> s;
    Dropped dropped;
    std::string why = decodePayload(raw, &s.msg, &dropped);
    if (why.empty() && check && *check) why = (*check)(s.msg, raw.key, raw.writer);
    const std::int64_t parsed_at = panoptes::steadyNs();
    if (!why.empty()) why = printable(why, 200);
    {
      std::unique_lock lock(mutex_);
      if (!why.empty()) {
        const auto n = ++stats_.malformed;
        stats_.last_malformed = why;
        lock.unlock();
        reportMalformed(spec(topic_).name, raw.key, n, why);
        return;
      }
      if (dropped.count > 0) {
        const auto n = stats_.elements_dropped += static_cast<std::uint64_t>(dropped.count);
        lock.unlock();
        reportMalformed(spec(topic_).name, raw.key, n,
                        "dropped " + std::to_string(dropped.count) + " element(s) and kept the rest; " + dropped.first);
        lock.lock();
      }
      bool restarted = false;
      stats_.drops += seq_.observe(raw.key, raw.writer, raw.seq, &restarted);
      if (restarted) ++stats_.restarts;
      ++stats_.received;
      s.info = SampleInfo{std::string(raw.key), raw.seq, raw.stamp_ns, raw.sent_ns, raw.receive_ns,
                          parsed_at - parse_start, parsed_at, raw.writer};
      if (!callback_) {
        if (queue_.size() >= capacity_) {
          queue_.pop_front();
          ++stats_.overflow;
        }
        queue_.push_back(std::move(s));
        lock.unlock();
        cv_.notify_one();
        return;
      }
    }
    callback_(std::move(s));
  }

  Topic topic_;
  Callback callback_;
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Sample<Msg>> queue_;
  bool closed_ = false;
  std::string key_filter_;
  std::shared_ptr<const WriterCheck> check_;
  SubscriberStats stats_;
  SequenceTracker seq_;
  std::unique_ptr<RawReader> reader_;  // last: destroyed first
};

}  // namespace panoptes::bus
