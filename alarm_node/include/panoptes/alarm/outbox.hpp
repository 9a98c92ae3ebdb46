#pragma once
// A sink's outbox on disk: append-only segment files of length-prefixed,
// CRC-checked records, and a delivery cursor (the last sequence number that
// is done with). No DDS, no alarm types: payloads are bytes.
//
//   auto made = alarm::Outbox::open({.dir = "/var/lib/panoptes/outbox/mqtt"}, &error);
//   outbox->append({payload});            // true: written and fdatasync'd
//   while (auto e = outbox->front()) {    // the oldest not yet done with
//     if (deliver(e->payload)) outbox->ack(e->seq);
//   }
//
// Layout of `dir`: `<first seq, 20 digits>.seg` segment files and `cursor`.
// A record, little-endian:
//   u32 magic 'PXOB' | u32 payload length | u64 seq | i64 appended (wall ns)
//   | u32 CRC-32 of the 24 bytes before it and the payload | payload
// open() reads every segment: a record cut short or whose header is bad (a
// crash during a write) ends its segment, which is cut back there with a
// log line; a record whose CRC does not match is skipped with a log line
// and counted as corrupt. Nothing in a damaged file makes open() fail or
// crash; only a folder that cannot be created or written does.
//
// Bounds: an append that would take the outbox past max_bytes drops the
// oldest segment first (its records not yet done with are counted as
// dropped and logged); a record waiting longer than max_age_s is expired by
// front() (counted, logged). A segment whose records are all done with is
// removed. The cursor is written (fdatasync, rename) on each ack, so after a
// restart only what was not acknowledged is delivered again.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace panoptes::alarm {

struct OutboxOptions {
  std::filesystem::path dir;
  std::uint64_t max_bytes = 64ull << 20;  // all segments together
  double max_age_s = 86400;               // <= 0: no age limit
  std::uint64_t segment_bytes = 0;        // 0: max_bytes / 8, within 4 KiB .. 16 MiB
  // Where problems are told (a torn tail cut, a drop, an expiry); empty: nowhere.
  std::function<void(const std::string&)> log;
  // Wall clock in ns since the epoch (records are stamped with it and expire
  // by it); empty: the system clock.
  std::function<std::int64_t()> now_ns;
};

struct OutboxStats {
  std::uint64_t appended = 0;         // accepted (on disk) since open
  std::uint64_t acked = 0;            // done with since open
  std::uint64_t dropped_full = 0;     // pushed out by max_bytes before they were done with
  std::uint64_t dropped_write = 0;    // not accepted: the write or sync failed (full disk, I/O error)
  std::uint64_t expired = 0;          // waited longer than max_age_s
  std::uint64_t corrupt = 0;          // records skipped at open: CRC mismatch
  std::uint64_t truncated_bytes = 0;  // cut from torn tails at open
  std::uint64_t pending = 0;          // on disk, not yet done with
  std::uint64_t bytes = 0;            // size of all segments
  std::uint64_t replayed = 0;         // pending at open (from before the restart)
};

class Outbox {
 public:
  struct Entry {
    std::uint64_t seq = 0;
    std::int64_t appended_ns = 0;
    std::string payload;
  };

  // nullptr and `error` ("outbox <dir>: ...") when the folder cannot be
  // used (not creatable, not writable, not readable).
  static std::unique_ptr<Outbox> open(OutboxOptions options, std::string* error);
  ~Outbox();
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;

  // Appends the payloads in order and syncs them to disk once. True when
  // every one is on disk; on a failed write or sync none of them is kept
  // (the segment is cut back), each counts as dropped_write and `error`
  // says why. A payload larger than max_bytes is refused the same way.
  bool append(const std::vector<std::string_view>& payloads, std::string* error = nullptr);

  // The oldest record not yet done with; records older than max_age_s on
  // the way are expired. nullopt when there is none, or when the record
  // cannot be read back (logged; it is then skipped as corrupt).
  std::optional<Entry> front();
  // Done with every record up to `seq` (delivered, or given up on): the
  // cursor is written and segments wholly done with are removed. False
  // (and logged) when the cursor cannot be written: the records are then
  // delivered again after a restart.
  bool ack(std::uint64_t seq);

  bool empty() const;
  OutboxStats stats() const;
  const std::filesystem::path& dir() const;

 private:
  struct State;
  explicit Outbox(std::unique_ptr<State> state);
  std::unique_ptr<State> s_;
};

}  // namespace panoptes::alarm
