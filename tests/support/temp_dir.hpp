#pragma once
// A fresh folder under the system temp dir, removed with everything in it
// when the object goes: <tmp>/<prefix>_<pid>_<n>.
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>

namespace panoptes::testing {

struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix = "panoptes_test") {
    static std::atomic<int> n{0};
    path = std::filesystem::temp_directory_path() /
           (prefix + "_" + std::to_string(getpid()) + "_" + std::to_string(n++));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace panoptes::testing
