#pragma once
// Small file helpers for the tests and benches.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace panoptes::testing {

// The whole content of a file ("" when it cannot be read). A read that
// fails midway counts as unreadable: libstdc++'s filebuf throws from
// std::istreambuf_iterator then, whatever the stream's exception mask, as
// for /proc/<pid>/cmdline of a process exiting while it is read (ESRCH).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  try {
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  } catch (const std::ios_base::failure&) {
    return "";
  }
}

}  // namespace panoptes::testing
