#pragma once
// The pieces Panoptes's own file formats share (the alarm outbox, the
// alarm state file, a camera's recording): little-endian integers in a
// byte buffer, CRC-32 (zlib's), a write(2) loop and a folder's fsync. No DDS.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string_view>

namespace panoptes::fileio {

inline void putU32(char* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
inline void putU64(char* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
inline std::uint32_t getU32(const char* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}
inline std::uint64_t getU64(const char* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

// CRC-32 of `bytes`, continuing `crc` (0 to start).
std::uint32_t crc32(std::string_view bytes, std::uint32_t crc = 0);

// Writes all of `n` bytes at the file offset (retrying short writes and
// EINTR); false with errno set when it cannot.
bool writeAll(int fd, const char* p, std::size_t n);

// fsync of a folder, so a rename or removal in it is on disk.
bool syncDir(const std::filesystem::path& dir);

}  // namespace panoptes::fileio
