#pragma once
// Small file helpers for the tests and benches.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace panoptes::testing {

// The whole content of a file ("" when it cannot be read).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace panoptes::testing
