// The alarm node's state file on real files in a temp folder: round trip,
// a file cut short or damaged anywhere (a clear message naming the file and
// what is wrong, the file kept aside, an empty start, never a crash), a bad
// entry skipped alone, and the atomic replace (a stale temp file from a
// crash mid-write leaves the last good state readable).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "panoptes/alarm/state_file.hpp"
#include "support/files.hpp"
#include "support/temp_dir.hpp"

namespace panoptes::alarm {
namespace {

namespace fs = std::filesystem;
using testing::slurp;

msg::Alarm alarm(const std::string& id, msg::AlarmState state, std::uint32_t updates) {
  msg::Alarm a;
  a.set_alarm_id(id);
  a.set_rule_id(id.substr(0, id.find('/')));
  a.set_rule_kind("zone_intrusion");
  a.set_state(state);
  a.add_target_ids(7);
  a.mutable_where()->set_x(1.5);
  a.set_zone_id("lobby");
  a.set_raised_time_ns(1'765'000'000'000'000'000);
  a.set_time_ns(1'765'000'003'000'000'000);
  a.set_update_count(updates);
  a.set_message("target 7 in zone 'lobby'");
  a.mutable_evidence()->add_cameras("cam1");
  return a;
}

msg::AlarmNodeState twoActive() {
  msg::AlarmNodeState s;
  *s.add_active() = alarm("intrusion/t7/1765000000000000000", msg::UPDATED, 3);
  *s.add_active() = alarm("crowd/lobby/1765000000000000000", msg::RAISED, 0);
  s.set_written_ns(42);
  return s;
}

void put(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

TEST(AlarmStateFile, RoundTripKeepsEveryField) {
  testing::TempDir dir("alarm_state");
  const fs::path path = dir.path / "sub" / "state";  // the folder is made
  const msg::AlarmNodeState s = twoActive();
  ASSERT_EQ(saveAlarmState(path, s), "");
  const LoadedAlarmState back = loadAlarmState(path);
  EXPECT_TRUE(back.found);
  EXPECT_TRUE(back.problems.empty()) << back.problems.front();
  EXPECT_EQ(back.state.SerializeAsString(), s.SerializeAsString());
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
}

TEST(AlarmStateFile, NoFileIsAnEmptyStartWithoutAProblem) {
  testing::TempDir dir("alarm_state");
  const LoadedAlarmState back = loadAlarmState(dir.path / "state");
  EXPECT_FALSE(back.found);
  EXPECT_TRUE(back.problems.empty());
  EXPECT_EQ(back.state.active_size(), 0);
}

// Every cut of a good file and every flipped byte is caught, reported with
// the path, and the damaged file is kept aside.
TEST(AlarmStateFile, EveryTruncationAndEveryFlippedByteIsReportedNeverLoaded) {
  testing::TempDir dir("alarm_state");
  const std::string good = encodeAlarmState(twoActive());
  const fs::path path = dir.path / "state";
  for (std::size_t cut = 0; cut < good.size(); ++cut) {
    put(path, good.substr(0, cut));
    const LoadedAlarmState back = loadAlarmState(path);
    ASSERT_EQ(back.problems.size(), 1u) << "cut at " << cut;
    EXPECT_EQ(back.problems[0].rfind(path.string() + ": ", 0), 0u) << back.problems[0];
    EXPECT_NE(back.problems[0].find("truncated"), std::string::npos) << back.problems[0];
    EXPECT_EQ(back.state.active_size(), 0);
    EXPECT_FALSE(fs::exists(path)) << "a damaged file stays where the next save writes";
    EXPECT_EQ(slurp(path.string() + ".damaged"), good.substr(0, cut)) << "the damaged file is kept for a human";
  }
  for (std::size_t i = 0; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] = static_cast<char>(bad[i] ^ 0x10);
    put(path, bad);
    const LoadedAlarmState back = loadAlarmState(path);
    ASSERT_EQ(back.problems.size(), 1u) << "byte " << i << " flipped";
    EXPECT_EQ(back.state.active_size(), 0) << "byte " << i;
  }
}

TEST(AlarmStateFile, MessagesSayWhatIsWrongAndWhere) {
  const std::string good = encodeAlarmState(twoActive());
  auto why = [](const std::string& bytes) {
    auto d = decodeAlarmState(bytes);
    return d.ok() ? std::string("decoded") : d.error().message;
  };
  EXPECT_EQ(why(good), "decoded");
  EXPECT_NE(why(good.substr(0, 10)).find("10 bytes, less than the 16-byte header"), std::string::npos);
  EXPECT_NE(why(good.substr(0, 20)).find("the header says " + std::to_string(good.size() - 16) + " bytes of state, 4 present"),
            std::string::npos)
      << why(good.substr(0, 20));
  EXPECT_NE(why("GARBAGE-GARBAGE-GARBAGE").find("not an alarm state file: magic"), std::string::npos);
  EXPECT_NE(why(good + "xx").find("2 bytes after the end of the state (offset " + std::to_string(good.size()) + ")"),
            std::string::npos);
  std::string flipped = good;
  flipped[good.size() - 1] ^= 1;
  EXPECT_NE(why(flipped).find("CRC mismatch"), std::string::npos);
  std::string version = good;
  version[4] = 9;
  EXPECT_NE(why(version).find("format version 9 at offset 4"), std::string::npos);
}

TEST(AlarmStateFile, ABadEntryIsSkippedAloneAndNamedByItsIndex) {
  testing::TempDir dir("alarm_state");
  msg::AlarmNodeState s = twoActive();
  *s.add_active() = alarm("x/t1/5", msg::CLEARED, 0);  // not an active state
  msg::Alarm no_rule = alarm("y/t2/5", msg::RAISED, 0);
  no_rule.clear_rule_id();
  *s.add_active() = no_rule;
  const fs::path path = dir.path / "state";
  ASSERT_EQ(saveAlarmState(path, s), "");
  const LoadedAlarmState back = loadAlarmState(path);
  ASSERT_EQ(back.problems.size(), 2u);
  EXPECT_NE(back.problems[0].find("active[2]: alarm x/t1/5: state CLEARED is not an active one; skipped"),
            std::string::npos)
      << back.problems[0];
  EXPECT_NE(back.problems[1].find("active[3]: alarm y/t2/5: rule_id is empty"), std::string::npos) << back.problems[1];
  ASSERT_EQ(back.state.active_size(), 2);
  EXPECT_EQ(back.state.active(0).alarm_id(), "intrusion/t7/1765000000000000000");
  EXPECT_TRUE(fs::exists(path)) << "a file with a bad entry is not moved aside";
}

TEST(AlarmStateFile, ReplaceIsAtomicAStaleTempFileChangesNothing) {
  testing::TempDir dir("alarm_state");
  const fs::path path = dir.path / "state";
  ASSERT_EQ(saveAlarmState(path, twoActive()), "");
  // A crash in the middle of the next save leaves its temp file half written.
  msg::AlarmNodeState next;
  *next.add_active() = alarm("other/t9/1", msg::RAISED, 0);
  const std::string half = encodeAlarmState(next).substr(0, 20);
  put(path.string() + ".tmp", half);
  LoadedAlarmState back = loadAlarmState(path);
  EXPECT_TRUE(back.problems.empty());
  EXPECT_EQ(back.state.active_size(), 2) << "the last complete state, not the half-written one";
  // The next save replaces both.
  ASSERT_EQ(saveAlarmState(path, next), "");
  back = loadAlarmState(path);
  ASSERT_EQ(back.state.active_size(), 1);
  EXPECT_EQ(back.state.active(0).alarm_id(), "other/t9/1");
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
  // An empty state is a valid state (no active alarm), not a missing one.
  ASSERT_EQ(saveAlarmState(path, msg::AlarmNodeState{}), "");
  back = loadAlarmState(path);
  EXPECT_TRUE(back.found);
  EXPECT_TRUE(back.problems.empty());
  EXPECT_EQ(back.state.active_size(), 0);
  // Removed: no file, the empty state; removing again is no error.
  EXPECT_EQ(removeAlarmState(path), "");
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(loadAlarmState(path).found);
  EXPECT_EQ(removeAlarmState(path), "");
}

TEST(AlarmStateFile, AFolderThatCannotBeWrittenIsAnErrorNotACrash) {
  testing::TempDir dir("alarm_state");
  put(dir.path / "file", "x");
  const std::string why = saveAlarmState(dir.path / "file" / "state", twoActive());
  EXPECT_NE(why.find("cannot create"), std::string::npos) << why;
}

}  // namespace
}  // namespace panoptes::alarm
