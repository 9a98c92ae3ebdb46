// The outbox on disk (outbox.hpp): segments, records, the cursor.
#include "panoptes/alarm/outbox.hpp"

#include "panoptes/common/file_io.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <mutex>

namespace panoptes::alarm {
namespace {

namespace fs = std::filesystem;

constexpr std::uint32_t kRecordMagic = 0x424F5850;  // "PXOB" little-endian
constexpr std::uint32_t kCursorMagic = 0x434F5850;  // "PXOC"
constexpr std::size_t kHeader = 28;                 // magic, length, seq, time, crc
constexpr std::size_t kCursorSize = 16;             // magic, seq, crc
constexpr std::uint32_t kMaxPayload = 256u << 20;   // a length beyond this is a bad header
constexpr const char* kSegmentSuffix = ".seg";

using fileio::getU32;
using fileio::getU64;
using fileio::putU32;
using fileio::putU64;
using fileio::syncDir;

std::uint32_t crcOf(const char* header24, std::string_view payload) {
  return fileio::crc32(payload, fileio::crc32(std::string_view(header24, 24)));
}

std::string errnoText() { return std::strerror(errno); }

// Writes all of `data` at `offset`; false with errno set when it cannot.
bool pwriteAll(int fd, const char* data, std::size_t size, off_t offset) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pwrite(fd, data + done, size - done, offset + static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    if (n == 0) {
      errno = ENOSPC;
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  return true;
}

bool preadAll(int fd, char* data, std::size_t size, off_t offset) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd, data + done, size - done, offset + static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

std::string segmentName(std::uint64_t first_seq) {
  std::string digits = std::to_string(first_seq);
  return std::string(20 - std::min<std::size_t>(20, digits.size()), '0') + digits + kSegmentSuffix;
}

// The first seq a segment's name carries, or nullopt for another file.
std::optional<std::uint64_t> segmentSeq(const std::string& name) {
  const std::size_t n = std::strlen(kSegmentSuffix);
  if (name.size() != 20 + n || name.compare(20, n, kSegmentSuffix) != 0) return std::nullopt;
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < 20; ++i) {
    if (name[i] < '0' || name[i] > '9') return std::nullopt;
    v = v * 10 + static_cast<std::uint64_t>(name[i] - '0');
  }
  return v;
}

std::int64_t systemNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

struct Outbox::State {
  struct Segment {
    std::uint64_t first_seq = 0;
    fs::path path;
    std::uint64_t size = 0;
    std::uint64_t last_seq = 0;  // 0: no record yet
  };
  struct Index {
    std::uint64_t seq = 0;
    std::int64_t appended_ns = 0;
    std::uint64_t segment = 0;  // its segment's first_seq
    std::uint64_t offset = 0;
    std::uint32_t length = 0;   // payload bytes
  };

  OutboxOptions o;
  mutable std::mutex mutex;
  std::deque<Segment> segments;  // oldest first; the last one is appended to
  std::deque<Index> pending;     // not yet done with, in seq order
  std::uint64_t acked = 0;       // every seq up to this one is done with
  std::uint64_t next_seq = 1;
  int active_fd = -1;            // segments.back(), open for writing
  int lock_fd = -1;              // `lock`, flock'd: one process per outbox
  OutboxStats st;

  void log(const std::string& line) const {
    if (o.log) o.log("outbox " + o.dir.string() + ": " + line);
  }
  std::int64_t now() const { return o.now_ns ? o.now_ns() : systemNowNs(); }
  std::uint64_t bytes() const {
    std::uint64_t b = 0;
    for (const auto& s : segments) b += s.size;
    return b;
  }

  void closeActive() {
    if (active_fd >= 0) ::close(active_fd);
    active_fd = -1;
  }

  // --- the cursor --------------------------------------------------------------

  std::uint64_t readCursor() const {
    const fs::path p = o.dir / "cursor";
    const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      if (errno != ENOENT) log("cannot read the cursor (" + errnoText() + "): every record on disk is delivered again");
      return 0;
    }
    char buf[kCursorSize];
    const bool read = preadAll(fd, buf, sizeof buf, 0);
    ::close(fd);
    const auto crc = fileio::crc32(std::string_view(buf, 12));
    if (!read || getU32(buf) != kCursorMagic || getU32(buf + 12) != crc) {
      log("the cursor file " + p.string() + " is damaged: every record on disk is delivered again");
      return 0;
    }
    return getU64(buf + 4);
  }

  bool writeCursor() {
    char buf[kCursorSize];
    putU32(buf, kCursorMagic);
    putU64(buf + 4, acked);
    putU32(buf + 12, fileio::crc32(std::string_view(buf, 12)));
    const fs::path tmp = o.dir / "cursor.tmp";
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    bool ok = fd >= 0 && pwriteAll(fd, buf, sizeof buf, 0) && ::fdatasync(fd) == 0;
    const std::string why = ok ? "" : errnoText();
    if (fd >= 0) ::close(fd);
    if (ok && ::rename(tmp.c_str(), (o.dir / "cursor").c_str()) != 0) ok = false;
    if (!ok) {
      log("cannot write the cursor (" + (why.empty() ? errnoText() : why) +
          "): what was delivered since may be delivered again after a restart");
    }
    return ok;
  }

  // --- segments ----------------------------------------------------------------

  // Reads one segment at open: its records after the cursor go to
  // `pending`; a torn tail is cut.
  void scan(Segment& seg) {
    const int fd = ::open(seg.path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) {
      log("cannot open " + seg.path.filename().string() + " (" + errnoText() + "): its records are skipped");
      return;
    }
    struct stat stt {};
    fstat(fd, &stt);
    const auto size = static_cast<std::uint64_t>(stt.st_size);
    std::uint64_t off = 0;
    std::string payload;
    std::string cut_reason;
    while (off < size) {
      char h[kHeader];
      if (size - off < kHeader) {
        cut_reason = "a record header cut short";
        break;
      }
      if (!preadAll(fd, h, kHeader, static_cast<off_t>(off))) {
        cut_reason = "unreadable (" + errnoText() + ")";
        break;
      }
      const std::uint32_t len = getU32(h + 4);
      if (getU32(h) != kRecordMagic || len > kMaxPayload) {
        cut_reason = "not a record header";
        break;
      }
      if (size - off - kHeader < len) {
        cut_reason = "a record cut short (" + std::to_string(size - off - kHeader) + " of " +
                     std::to_string(len) + " payload bytes)";
        break;
      }
      payload.resize(len);
      if (!preadAll(fd, payload.data(), len, static_cast<off_t>(off + kHeader))) {
        cut_reason = "unreadable (" + errnoText() + ")";
        break;
      }
      const std::uint64_t seq = getU64(h + 8);
      if (crcOf(h, payload) != getU32(h + 24) || seq <= seg.last_seq || seq < seg.first_seq) {
        ++st.corrupt;
        log(seg.path.filename().string() + ": record at offset " + std::to_string(off) +
            " fails its CRC check: skipped (counted as corrupt)");
      } else {
        seg.last_seq = seq;
        if (seq > acked) {
          pending.push_back({seq, static_cast<std::int64_t>(getU64(h + 16)), seg.first_seq, off, len});
        }
      }
      off += kHeader + len;
    }
    if (off < size) {
      st.truncated_bytes += size - off;
      const bool cut = ::ftruncate(fd, static_cast<off_t>(off)) == 0 && ::fdatasync(fd) == 0;
      log(seg.path.filename().string() + ": " + cut_reason + " at offset " + std::to_string(off) + ": " +
          (cut ? "cut back, " : "could not be cut back (" + errnoText() + "), ") +
          std::to_string(size - off) + " byte(s) dropped");
    }
    seg.size = off;
    ::close(fd);
  }

  bool removeSegment(const Segment& seg) {
    if (::unlink(seg.path.c_str()) != 0 && errno != ENOENT) {
      log("cannot remove " + seg.path.filename().string() + " (" + errnoText() + ")");
      return false;
    }
    return true;
  }

  // Removes the oldest segments whose records are all done with (never the
  // one appended to).
  void removeDone() {
    while (segments.size() > 1 && segments.front().last_seq <= acked) {
      removeSegment(segments.front());
      segments.pop_front();
    }
  }

  // Drops the oldest segment to make room: its records not done with are
  // lost (counted, logged).
  void dropOldest() {
    const Segment seg = segments.front();
    if (segments.size() == 1) closeActive();
    std::uint64_t lost = 0;
    std::uint64_t from = 0;
    while (!pending.empty() && pending.front().segment == seg.first_seq) {
      if (!lost) from = pending.front().seq;
      ++lost;
      pending.pop_front();
    }
    removeSegment(seg);
    segments.pop_front();
    if (lost) {
      st.dropped_full += lost;
      log("full (max_bytes " + std::to_string(o.max_bytes) + "): dropped " + std::to_string(lost) +
          " undelivered record(s), seq " + std::to_string(from) + ".." + std::to_string(seg.last_seq));
    }
    if (seg.last_seq > acked) {
      acked = seg.last_seq;
      writeCursor();
    }
  }

  // A new segment starting at next_seq, open for writing.
  bool startSegment(std::string* why) {
    closeActive();
    Segment seg;
    seg.first_seq = next_seq;
    seg.path = o.dir / segmentName(next_seq);
    active_fd = ::open(seg.path.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (active_fd < 0) {
      *why = "cannot create " + seg.path.filename().string() + ": " + errnoText();
      return false;
    }
    if (!syncDir(o.dir)) {
      *why = "cannot sync the folder after creating " + seg.path.filename().string() + ": " + errnoText();
      closeActive();
      ::unlink(seg.path.c_str());
      return false;
    }
    segments.push_back(seg);
    return true;
  }

  void advance(std::uint64_t seq) {
    while (!pending.empty() && pending.front().seq <= seq) pending.pop_front();
    if (seq > acked) {
      acked = seq;
      writeCursor();
    }
    removeDone();
  }

  const Segment* segmentOf(std::uint64_t first_seq) const {
    for (const auto& s : segments)
      if (s.first_seq == first_seq) return &s;
    return nullptr;
  }

  // The payload of an indexed record, checked again; nullopt when it no
  // longer reads back (logged).
  std::optional<std::string> read(const Index& at) {
    const Segment* seg = segmentOf(at.segment);
    const int fd = seg ? ::open(seg->path.c_str(), O_RDONLY | O_CLOEXEC) : -1;
    std::string payload(at.length, '\0');
    char h[kHeader];
    const bool ok = fd >= 0 && preadAll(fd, h, kHeader, static_cast<off_t>(at.offset)) &&
                    preadAll(fd, payload.data(), at.length, static_cast<off_t>(at.offset + kHeader)) &&
                    crcOf(h, payload) == getU32(h + 24) && getU64(h + 8) == at.seq;
    if (fd >= 0) ::close(fd);
    if (!ok) {
      log("record seq " + std::to_string(at.seq) + " does not read back (" +
          (seg ? seg->path.filename().string() : std::string("segment gone")) +
          ", offset " + std::to_string(at.offset) + "): skipped (counted as corrupt)");
      return std::nullopt;
    }
    return payload;
  }
};

Outbox::Outbox(std::unique_ptr<State> state) : s_(std::move(state)) {}

Outbox::~Outbox() {
  s_->closeActive();
  if (s_->lock_fd >= 0) ::close(s_->lock_fd);
}

std::unique_ptr<Outbox> Outbox::open(OutboxOptions options, std::string* error) {
  auto s = std::make_unique<State>();
  s->o = std::move(options);
  const fs::path& dir = s->o.dir;
  auto fail = [&](const std::string& why) {
    if (error) *error = "outbox " + dir.string() + ": " + why;
    if (s->lock_fd >= 0) ::close(s->lock_fd);
    s->lock_fd = -1;
    return nullptr;
  };
  if (dir.empty()) return fail("no folder given");
  if (s->o.max_bytes < 2 * kHeader) return fail("max_bytes must be at least " + std::to_string(2 * kHeader));
  if (s->o.segment_bytes == 0) {
    s->o.segment_bytes = std::clamp<std::uint64_t>(s->o.max_bytes / 8, 4096, 16u << 20);
  }
  s->o.segment_bytes = std::min(s->o.segment_bytes, s->o.max_bytes);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return fail("cannot create the folder: " + ec.message());
  if (!fs::is_directory(dir, ec)) return fail("not a folder");
  if (::access(dir.c_str(), R_OK | W_OK | X_OK) != 0) return fail("not writable: " + errnoText());
  s->lock_fd = ::open((dir / "lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (s->lock_fd < 0) return fail("cannot create its lock file: " + errnoText());
  if (::flock(s->lock_fd, LOCK_EX | LOCK_NB) != 0) {
    const std::string why = errno == EWOULDBLOCK ? "in use by another process (lock held on " +
                                                        (dir / "lock").string() + ")"
                                                  : "cannot lock: " + errnoText();
    return fail(why);
  }

  s->acked = s->readCursor();
  std::vector<std::uint64_t> firsts;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (auto seq = segmentSeq(entry.path().filename().string())) firsts.push_back(*seq);
  }
  if (ec) return fail("cannot list the folder: " + ec.message());
  std::sort(firsts.begin(), firsts.end());
  std::uint64_t last = s->acked;
  for (const std::uint64_t first : firsts) {
    State::Segment seg;
    seg.first_seq = first;
    seg.path = dir / segmentName(first);
    s->scan(seg);
    last = std::max({last, seg.last_seq, first > 0 ? first - 1 : 0});
    s->segments.push_back(seg);
  }
  // Records must come in seq order across segments; a segment whose records
  // overlap an earlier one's is taken as written (the index stays sorted).
  std::stable_sort(s->pending.begin(), s->pending.end(),
                   [](const State::Index& a, const State::Index& b) { return a.seq < b.seq; });
  s->next_seq = last + 1;
  // Segments wholly done with (or empty) go; the newest one is appended to
  // while it has room.
  while (!s->segments.empty() && s->segments.front().last_seq <= s->acked) {
    s->removeSegment(s->segments.front());
    s->segments.pop_front();
  }
  if (!s->segments.empty() && s->segments.back().size < s->o.segment_bytes) {
    s->active_fd = ::open(s->segments.back().path.c_str(), O_RDWR | O_CLOEXEC);
  }
  s->st.replayed = s->pending.size();
  if (!s->pending.empty()) {
    s->log(std::to_string(s->pending.size()) + " undelivered record(s) from before, seq " +
           std::to_string(s->pending.front().seq) + ".." + std::to_string(s->pending.back().seq) +
           ": delivered again");
  }
  return std::unique_ptr<Outbox>(new Outbox(std::move(s)));
}

bool Outbox::append(const std::vector<std::string_view>& payloads, std::string* error) {
  State& s = *s_;
  std::lock_guard lock(s.mutex);
  const std::uint64_t first_seq = s.next_seq;
  std::uint64_t total = 0;
  for (const auto& p : payloads) total += kHeader + p.size();
  auto refuse = [&](const std::string& why) {
    s.st.dropped_write += payloads.size();
    s.log("cannot take " + std::to_string(payloads.size()) + " record(s): " + why + " (counted as dropped)");
    if (error) *error = "outbox " + s.o.dir.string() + ": " + why;
    return false;
  };
  if (payloads.empty()) return true;
  if (total > s.o.max_bytes) {
    return refuse(std::to_string(total) + " bytes is more than max_bytes " + std::to_string(s.o.max_bytes));
  }
  while (!s.segments.empty() && s.bytes() + total > s.o.max_bytes) s.dropOldest();

  // Where each segment stood before, to take the batch back on a failure.
  struct Touched {
    std::size_t index;
    std::uint64_t size;
    std::uint64_t last_seq;
    bool created;
    int fd;
  };
  std::vector<Touched> touched;
  auto touch = [&](bool created) {
    touched.push_back({s.segments.size() - 1, s.segments.back().size, s.segments.back().last_seq, created,
                       s.active_fd});
  };
  auto undo = [&](const std::string& why) {
    for (auto t = touched.rbegin(); t != touched.rend(); ++t) {
      State::Segment& seg = s.segments[t->index];
      if (t->created) {
        ::close(t->fd);
        ::unlink(seg.path.c_str());
        s.segments.erase(s.segments.begin() + static_cast<std::ptrdiff_t>(t->index));
      } else {
        if (::ftruncate(t->fd, static_cast<off_t>(t->size)) != 0) {
          s.log("cannot cut " + seg.path.filename().string() + " back after a failed write (" + errnoText() +
                "): the next open cuts it");
        }
        seg.size = t->size;
        seg.last_seq = t->last_seq;
      }
    }
    // The fd of a segment rotated away in this batch was kept for the sync;
    // the one still active stays open, a created one is closed above.
    for (const auto& t : touched)
      if (!t.created && t.fd != s.active_fd) ::close(t.fd);
    if (!touched.empty() && touched.back().created) s.active_fd = -1;
    if (s.active_fd < 0 && !s.segments.empty() && s.segments.back().size < s.o.segment_bytes) {
      s.active_fd = ::open(s.segments.back().path.c_str(), O_RDWR | O_CLOEXEC);
    }
    s.next_seq = first_seq;
    return refuse(why);
  };

  std::vector<State::Index> added;
  std::string record;
  const std::int64_t now = s.now();
  std::uint64_t seq = s.next_seq;
  for (const auto& p : payloads) {
    const std::uint64_t size = kHeader + p.size();
    const bool full = s.active_fd >= 0 && s.segments.back().size > 0 &&
                      s.segments.back().size + size > s.o.segment_bytes;
    if (s.active_fd < 0 || full) {
      // A full segment written to in this batch stays open (in `touched`)
      // for the sync; one that was not is closed by startSegment.
      if (full && !touched.empty() && touched.back().fd == s.active_fd) s.active_fd = -1;
      std::string why;
      s.next_seq = seq;
      if (!s.startSegment(&why)) return undo(why);
      touch(true);
    } else if (touched.empty() || touched.back().fd != s.active_fd) {
      touch(false);
    }
    State::Segment& seg = s.segments.back();
    record.resize(kHeader);
    putU32(record.data(), kRecordMagic);
    putU32(record.data() + 4, static_cast<std::uint32_t>(p.size()));
    putU64(record.data() + 8, seq);
    putU64(record.data() + 16, static_cast<std::uint64_t>(now));
    putU32(record.data() + 24, crcOf(record.data(), p));
    record.append(p.data(), p.size());
    if (!pwriteAll(s.active_fd, record.data(), record.size(), static_cast<off_t>(seg.size))) {
      return undo("cannot write to " + seg.path.filename().string() + ": " + errnoText());
    }
    added.push_back({seq, now, seg.first_seq, seg.size, static_cast<std::uint32_t>(p.size())});
    seg.size += size;
    seg.last_seq = seq;
    ++seq;
  }
  for (const auto& t : touched) {
    if (::fdatasync(t.fd) != 0) {
      return undo("cannot sync " + s.segments[t.index].path.filename().string() + ": " + errnoText());
    }
  }
  for (const auto& t : touched)
    if (t.fd != s.active_fd) ::close(t.fd);
  s.next_seq = seq;
  s.st.appended += added.size();
  s.pending.insert(s.pending.end(), added.begin(), added.end());
  return true;
}

std::optional<Outbox::Entry> Outbox::front() {
  State& s = *s_;
  std::lock_guard lock(s.mutex);
  const std::int64_t max_age_ns =
      s.o.max_age_s > 0 ? static_cast<std::int64_t>(s.o.max_age_s * 1e9) : 0;
  std::uint64_t expired = 0, expired_from = 0, done_to = 0;
  std::optional<Entry> out;
  const std::int64_t now = max_age_ns ? s.now() : 0;
  while (!s.pending.empty()) {
    const State::Index head = s.pending.front();
    if (max_age_ns && now - head.appended_ns > max_age_ns) {
      if (!expired) expired_from = head.seq;
      ++expired;
      done_to = head.seq;
      s.pending.pop_front();
      continue;
    }
    auto payload = s.read(head);
    if (!payload) {
      ++s.st.corrupt;
      done_to = head.seq;
      s.pending.pop_front();
      continue;
    }
    out = Entry{head.seq, head.appended_ns, std::move(*payload)};
    break;
  }
  if (expired) {
    s.st.expired += expired;
    s.log("expired " + std::to_string(expired) + " record(s) older than max_age_s " +
          std::to_string(s.o.max_age_s) + ", seq " + std::to_string(expired_from) + ".." +
          std::to_string(done_to));
  }
  if (done_to) s.advance(done_to);
  return out;
}

bool Outbox::ack(std::uint64_t seq) {
  State& s = *s_;
  std::lock_guard lock(s.mutex);
  std::uint64_t n = 0;
  for (const auto& p : s.pending) {
    if (p.seq > seq) break;
    ++n;
  }
  s.st.acked += n;
  while (!s.pending.empty() && s.pending.front().seq <= seq) s.pending.pop_front();
  if (seq <= s.acked) return true;
  s.acked = seq;
  const bool ok = s.writeCursor();
  s.removeDone();
  return ok;
}

bool Outbox::empty() const {
  std::lock_guard lock(s_->mutex);
  return s_->pending.empty();
}

OutboxStats Outbox::stats() const {
  std::lock_guard lock(s_->mutex);
  OutboxStats st = s_->st;
  st.pending = s_->pending.size();
  st.bytes = s_->bytes();
  return st;
}

const std::filesystem::path& Outbox::dir() const { return s_->o.dir; }

}  // namespace panoptes::alarm
