// The outbox core on real files: records, torn tails, CRC mismatches,
// bounds, expiry, the cursor across a reopen.
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "support/temp_dir.hpp"
#include "panoptes/alarm/outbox.hpp"

namespace panoptes::alarm {
namespace {

namespace fs = std::filesystem;

struct TempDir : testing::TempDir {
  TempDir() : testing::TempDir("panoptes_outbox_test") {}
};

// An outbox with a clock the test moves, and every log line kept.
struct Box {
  std::vector<std::string> logs;
  std::int64_t now = 1'765'000'000'000'000'000;
  std::unique_ptr<Outbox> box;
  std::string error;

  bool open(const fs::path& dir, std::uint64_t max_bytes = 1 << 20, double max_age_s = 0,
            std::uint64_t segment_bytes = 0) {
    box.reset();
    OutboxOptions o;
    o.dir = dir;
    o.max_bytes = max_bytes;
    o.max_age_s = max_age_s;
    o.segment_bytes = segment_bytes;
    o.log = [this](const std::string& line) { logs.push_back(line); };
    o.now_ns = [this] { return now; };
    box = Outbox::open(o, &error);
    return box != nullptr;
  }
  bool logged(const std::string& part) const {
    for (const auto& l : logs)
      if (l.find(part) != std::string::npos) return true;
    return false;
  }
  std::string allLogs() const {
    std::string all;
    for (const auto& l : logs) all += l + "\n";
    return all;
  }
  // Takes every record from the front, acking each; their payloads.
  std::vector<std::string> drain() {
    std::vector<std::string> out;
    while (auto e = box->front()) {
      out.push_back(e->payload);
      box->ack(e->seq);
    }
    return out;
  }
};

std::vector<fs::path> segments(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".seg") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> payloads(int n, const std::string& prefix = "alarm ") {
  std::vector<std::string> out;
  for (int i = 0; i < n; ++i) out.push_back(prefix + std::to_string(i));
  return out;
}

bool append(Outbox& box, const std::vector<std::string>& ps) {
  std::vector<std::string_view> views(ps.begin(), ps.end());
  return box.append(views);
}

TEST(AlarmOutbox, AppendsInOrderAndAcksAcrossAReopen) {
  TempDir dir;
  Box b;
  ASSERT_TRUE(b.open(dir.path)) << b.error;
  ASSERT_TRUE(append(*b.box, payloads(5)));
  EXPECT_EQ(b.box->stats().pending, 5u);
  // Deliver two, then "restart": only the other three come back.
  for (int i = 0; i < 2; ++i) {
    auto e = b.box->front();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->payload, "alarm " + std::to_string(i));
    EXPECT_EQ(e->appended_ns, b.now);
    b.box->ack(e->seq);
  }
  ASSERT_TRUE(b.open(dir.path)) << b.error;
  EXPECT_EQ(b.box->stats().replayed, 3u);
  EXPECT_TRUE(b.logged("3 undelivered record(s) from before")) << b.allLogs();
  EXPECT_EQ(b.drain(), (std::vector<std::string>{"alarm 2", "alarm 3", "alarm 4"}));
  // Everything done with: nothing after another reopen, and new records
  // go on with higher sequence numbers.
  ASSERT_TRUE(b.open(dir.path)) << b.error;
  EXPECT_TRUE(b.box->empty());
  ASSERT_TRUE(append(*b.box, {"later"}));
  auto e = b.box->front();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->seq, 6u);
}

TEST(AlarmOutbox, ATornTailIsCutBackWithALogLine) {
  TempDir dir;
  Box b;
  ASSERT_TRUE(b.open(dir.path));
  ASSERT_TRUE(append(*b.box, payloads(3)));
  b.box.reset();
  const auto seg = segments(dir.path);
  ASSERT_EQ(seg.size(), 1u);
  const auto whole = fs::file_size(seg[0]);
  // A crash in the middle of the next record: half a header, then (second
  // case) a header whose payload is cut short.
  for (const std::string& tail : {std::string("PXOB\x05", 5), std::string("PXOB\x40\0\0\0", 8) + std::string(40, 'x')}) {
    {
      std::ofstream f(seg[0], std::ios::binary | std::ios::app);
      f << tail;
    }
    b.logs.clear();
    ASSERT_TRUE(b.open(dir.path)) << b.error;
    EXPECT_EQ(fs::file_size(seg[0]), whole);
    EXPECT_TRUE(b.logged("at offset " + std::to_string(whole))) << b.allLogs();
    EXPECT_TRUE(b.logged("cut back")) << b.allLogs();
    EXPECT_EQ(b.box->stats().truncated_bytes, tail.size());
    EXPECT_EQ(b.box->stats().pending, 3u);
  }
  // Appends after the cut go where the torn record was, and read back.
  ASSERT_TRUE(append(*b.box, {"after"}));
  ASSERT_TRUE(b.open(dir.path));
  EXPECT_EQ(b.drain(), (std::vector<std::string>{"alarm 0", "alarm 1", "alarm 2", "after"}));
}

TEST(AlarmOutbox, ARecordWithABadCrcIsSkippedAndCounted) {
  TempDir dir;
  Box b;
  ASSERT_TRUE(b.open(dir.path));
  ASSERT_TRUE(append(*b.box, {"first", "second", "third"}));
  b.box.reset();
  const auto seg = segments(dir.path);
  ASSERT_EQ(seg.size(), 1u);
  // Flip a byte of the second payload ("second" starts after the first
  // record, 28 + 5 bytes, and its own 28-byte header).
  {
    std::fstream f(seg[0], std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(28 + 5 + 28 + 2);
    f.put('X');
  }
  ASSERT_TRUE(b.open(dir.path)) << b.error;
  EXPECT_EQ(b.box->stats().corrupt, 1u);
  EXPECT_TRUE(b.logged("fails its CRC check")) << b.allLogs();
  EXPECT_EQ(b.drain(), (std::vector<std::string>{"first", "third"}));
}

TEST(AlarmOutbox, GarbageAndADamagedCursorNeverFailTheOpen) {
  TempDir dir;
  Box b;
  ASSERT_TRUE(b.open(dir.path));
  ASSERT_TRUE(append(*b.box, {"kept"}));
  b.box.reset();
  // A segment of random bytes and a cursor cut short.
  std::ofstream(dir.path / "00000000000000000099.seg", std::ios::binary) << std::string(300, '\x7f');
  std::ofstream(dir.path / "cursor", std::ios::binary) << "abc";
  ASSERT_TRUE(b.open(dir.path)) << b.error;
  EXPECT_TRUE(b.logged("cursor file")) << b.allLogs();
  EXPECT_TRUE(b.logged("not a record header")) << b.allLogs();
  EXPECT_EQ(b.drain(), (std::vector<std::string>{"kept"}));
}

TEST(AlarmOutbox, TheOldestSegmentIsDroppedPastMaxBytesAndCounted) {
  TempDir dir;
  Box b;
  // Records of 28 + 100 bytes, segments of 512 bytes (4 records), at most 2 KiB.
  ASSERT_TRUE(b.open(dir.path, 2048, 0, 512));
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(append(*b.box, {std::string(97, 'a') + std::to_string(100 + i)}));
  const OutboxStats st = b.box->stats();
  EXPECT_LE(st.bytes, 2048u);
  EXPECT_GT(st.dropped_full, 0u);
  EXPECT_EQ(st.dropped_full + st.pending, 40u);
  EXPECT_TRUE(b.logged("full (max_bytes 2048): dropped")) << b.allLogs();
  // What is left is the newest, in order, and survives a reopen.
  ASSERT_TRUE(b.open(dir.path, 2048, 0, 512));
  const auto left = b.drain();
  ASSERT_EQ(left.size(), st.pending);
  EXPECT_EQ(left.back(), std::string(97, 'a') + "139");
  // Delivered segments are removed: only the one appended to stays.
  EXPECT_LE(segments(dir.path).size(), 1u);
  // A record bigger than the whole outbox is refused, counted.
  EXPECT_FALSE(append(*b.box, {std::string(4096, 'z')}));
  EXPECT_EQ(b.box->stats().dropped_write, 1u);
}

TEST(AlarmOutbox, RecordsOlderThanMaxAgeAreExpiredAndCounted) {
  TempDir dir;
  Box b;
  ASSERT_TRUE(b.open(dir.path, 1 << 20, 60));
  ASSERT_TRUE(append(*b.box, {"old 1", "old 2"}));
  b.now += 30'000'000'000;
  ASSERT_TRUE(append(*b.box, {"young"}));
  b.now += 31'000'000'000;  // the first two are 61 s old, the last 31 s
  auto e = b.box->front();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->payload, "young");
  EXPECT_EQ(b.box->stats().expired, 2u);
  EXPECT_TRUE(b.logged("expired 2 record(s)")) << b.allLogs();
  // The expiry moved the cursor: a reopen does not bring them back.
  ASSERT_TRUE(b.open(dir.path, 1 << 20, 60));
  EXPECT_EQ(b.drain(), (std::vector<std::string>{"young"}));
}

TEST(AlarmOutbox, ASecondProcessCannotOpenTheSameOutbox) {
  TempDir dir;
  Box a, b;
  ASSERT_TRUE(a.open(dir.path));
  // flock is per open file description: a second open in this process
  // stands in for a second process.
  EXPECT_FALSE(b.open(dir.path));
  EXPECT_NE(b.error.find("in use by another process"), std::string::npos) << b.error;
  a.box.reset();
  EXPECT_TRUE(b.open(dir.path)) << b.error;
}

TEST(AlarmOutbox, AFolderThatCannotBeMadeIsAClearError) {
  TempDir dir;
  std::ofstream(dir.path / "file") << "x";
  Box b;
  EXPECT_FALSE(b.open(dir.path / "file" / "outbox"));
  EXPECT_NE(b.error.find("outbox " + (dir.path / "file" / "outbox").string() + ": cannot create the folder"),
            std::string::npos)
      << b.error;
}

}  // namespace
}  // namespace panoptes::alarm
