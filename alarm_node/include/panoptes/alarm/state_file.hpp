#pragma once
// The alarm node's state on disk (msg::AlarmNodeState, alarm_state.proto):
// the alarms it announced as active, written on every batch of alarm
// messages, read at start so the engine can reconcile (engine.hpp,
// Engine::restore). No DDS.
//
//   auto loaded = alarm::loadAlarmState(path);     // a missing file: empty, no problem
//   for (auto& p : loaded.problems) log(p);         // each names the file and what is wrong
//   ... engine.restore(...loaded.state.active()...) ...
//   std::string why = alarm::saveAlarmState(path, state);  // "" when written
//
// File layout, little-endian: u32 magic 'PXAS' | u32 format version (1) |
// u32 payload length | u32 CRC-32 of the payload | payload (the protobuf).
// save() is atomic: <path>.tmp written and fdatasync'd, renamed over
// <path>, the folder fsync'd; a crash at any point leaves the old file or
// the new one, never a mix. load() never fails hard: a file cut short, with
// a bad header or CRC, or that does not parse is reported ("<path>: ...")
// and moved aside to <path>.damaged (kept for a human, never overwritten
// by the next save), and the state is empty; an entry that makes no sense
// (no id, no rule, a state other than RAISED/UPDATED) is reported by its
// index and skipped, the others are kept.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "panoptes/alarm_state.pb.h"
#include "panoptes/common/expected.hpp"

namespace panoptes::alarm {

inline constexpr std::uint32_t kStateMagic = 0x53415850;  // "PXAS" little-endian
inline constexpr std::uint32_t kStateVersion = 1;
inline constexpr std::size_t kStateHeaderBytes = 16;

// The bytes of a state file, and back. decode's error says what is wrong
// (without the path: the caller adds it).
std::string encodeAlarmState(const msg::AlarmNodeState& state);
Expected<msg::AlarmNodeState> decodeAlarmState(std::string_view bytes);

struct LoadedAlarmState {
  msg::AlarmNodeState state;          // empty when there was no usable file
  std::vector<std::string> problems;  // "<path>: what is wrong", one per problem
  bool found = false;                 // a file was there (usable or not)
};
LoadedAlarmState loadAlarmState(const std::filesystem::path& path);

// Atomic replace (above). Creates the folder if needed. "" on success,
// else what failed ("cannot write <path>.tmp: No space left on device").
std::string saveAlarmState(const std::filesystem::path& path, const msg::AlarmNodeState& state);
// No active alarm and nothing unsent: the file goes (no file is the empty
// state), the folder fsync'd. "" on success or when there was none.
std::string removeAlarmState(const std::filesystem::path& path);

}  // namespace panoptes::alarm
