// The alarm node's state file: framing, atomic replace, checks on load
// (state_file.hpp).
#include "panoptes/alarm/state_file.hpp"

#include "panoptes/common/file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace panoptes::alarm {
namespace fs = std::filesystem;
namespace {

using fileio::getU32;
using fileio::putU32;
using fileio::syncDir;
using fileio::writeAll;

std::uint32_t crcOf(std::string_view bytes) { return fileio::crc32(bytes); }
std::string hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08x", v);
  return buf;
}
std::string errnoText() { return std::strerror(errno); }

// What is wrong with an active entry, or "".
std::string checkActive(const msg::Alarm& a) {
  auto plain = [](const std::string& s) {
    if (s.empty() || s.size() > 256) return false;
    for (const unsigned char c : s)
      if (c < 0x21 || c > 0x7e) return false;
    return true;
  };
  if (!plain(a.alarm_id())) return "alarm_id is empty or not a plain id";
  if (!plain(a.rule_id())) return "alarm " + a.alarm_id() + ": rule_id is empty or not a plain id";
  if (a.state() != msg::RAISED && a.state() != msg::UPDATED)
    return "alarm " + a.alarm_id() + ": state " + msg::AlarmState_Name(a.state()) + " is not an active one";
  if (a.raised_time_ns() <= 0) return "alarm " + a.alarm_id() + ": no raised_time_ns";
  return "";
}

}  // namespace

std::string encodeAlarmState(const msg::AlarmNodeState& state) {
  const std::string payload = state.SerializeAsString();
  std::string out(kStateHeaderBytes, '\0');
  putU32(out.data(), kStateMagic);
  putU32(out.data() + 4, kStateVersion);
  putU32(out.data() + 8, static_cast<std::uint32_t>(payload.size()));
  putU32(out.data() + 12, crcOf(payload));
  return out + payload;
}

Expected<msg::AlarmNodeState> decodeAlarmState(std::string_view bytes) {
  if (bytes.size() < kStateHeaderBytes)
    return Error{"truncated: " + std::to_string(bytes.size()) + " bytes, less than the " +
                 std::to_string(kStateHeaderBytes) + "-byte header"};
  if (getU32(bytes.data()) != kStateMagic)
    return Error{"not an alarm state file: magic " + hex(getU32(bytes.data())) + " at offset 0, want " +
                 hex(kStateMagic) + " ('PXAS')"};
  const std::uint32_t version = getU32(bytes.data() + 4);
  if (version != kStateVersion)
    return Error{"format version " + std::to_string(version) + " at offset 4, this build reads " +
                 std::to_string(kStateVersion)};
  const std::uint32_t length = getU32(bytes.data() + 8);
  const std::size_t present = bytes.size() - kStateHeaderBytes;
  if (present < length)
    return Error{"truncated: the header says " + std::to_string(length) + " bytes of state, " +
                 std::to_string(present) + " present (cut at offset " + std::to_string(bytes.size()) + ")"};
  if (present > length)
    return Error{std::to_string(present - length) + " bytes after the end of the state (offset " +
                 std::to_string(kStateHeaderBytes + length) + ")"};
  const std::string_view payload = bytes.substr(kStateHeaderBytes);
  const std::uint32_t stored = getU32(bytes.data() + 12), computed = crcOf(payload);
  if (stored != computed)
    return Error{"CRC mismatch: stored " + hex(stored) + ", computed " + hex(computed) + " over the " +
                 std::to_string(length) + " bytes from offset " + std::to_string(kStateHeaderBytes) +
                 ": the file is damaged"};
  msg::AlarmNodeState state;
  if (!state.ParseFromArray(payload.data(), static_cast<int>(payload.size())))
    return Error{"the " + std::to_string(length) + " bytes of state (CRC good) do not parse as AlarmNodeState"};
  return state;
}

LoadedAlarmState loadAlarmState(const fs::path& path) {
  LoadedAlarmState out;
  std::error_code ec;
  if (!fs::exists(path, ec)) return out;
  out.found = true;
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buf;
  buf << in.rdbuf();
  if (!in && !in.eof()) {
    out.problems.push_back(path.string() + ": cannot read (" + errnoText() + "); starting with no active alarms");
    return out;
  }
  auto decoded = decodeAlarmState(buf.str());
  if (!decoded) {
    fs::path aside = path;
    aside += ".damaged";
    fs::rename(path, aside, ec);
    out.problems.push_back(path.string() + ": " + decoded.error().message + "; starting with no active alarms (" +
                           (ec ? "could not move it aside: " + ec.message() : "kept as " + aside.string()) + ")");
    return out;
  }
  msg::AlarmNodeState& state = *decoded;
  for (int i = 0; i < state.active_size(); ++i) {
    const std::string why = checkActive(state.active(i));
    if (why.empty()) {
      *out.state.add_active() = state.active(i);
    } else {
      out.problems.push_back(path.string() + ": active[" + std::to_string(i) + "]: " + why + "; skipped");
    }
  }
  for (int i = 0; i < state.unsent_size(); ++i) {
    const msg::Alarm& a = state.unsent(i);
    if (a.alarm_id().empty() || a.state() == msg::ALARM_STATE_UNSPECIFIED) {
      out.problems.push_back(path.string() + ": unsent[" + std::to_string(i) + "]: no alarm id or state; skipped");
      continue;
    }
    *out.state.add_unsent() = a;
  }
  out.state.set_written_ns(state.written_ns());
  return out;
}

std::string saveAlarmState(const fs::path& path, const msg::AlarmNodeState& state) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return "cannot create " + dir.string() + ": " + ec.message();
  fs::path tmp = path;
  tmp += ".tmp";
  const std::string bytes = encodeAlarmState(state);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return "cannot create " + tmp.string() + ": " + errnoText();
  if (!writeAll(fd, bytes.data(), bytes.size()) || ::fdatasync(fd) != 0) {
    const std::string why = "cannot write " + tmp.string() + ": " + errnoText();
    ::close(fd);
    ::unlink(tmp.c_str());
    return why;
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = "cannot rename " + tmp.string() + " to " + path.string() + ": " + errnoText();
    ::unlink(tmp.c_str());
    return why;
  }
  if (!syncDir(dir)) return "cannot sync " + dir.string() + " after renaming the state: " + errnoText();
  return "";
}

std::string removeAlarmState(const fs::path& path) {
  if (::unlink(path.c_str()) != 0) {
    if (errno == ENOENT) return "";
    return "cannot remove " + path.string() + ": " + errnoText();
  }
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!syncDir(dir)) return "cannot sync " + dir.string() + " after removing the state: " + errnoText();
  return "";
}

}  // namespace panoptes::alarm
