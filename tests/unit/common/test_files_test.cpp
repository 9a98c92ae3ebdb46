// The tests' own file helper (tests/support/files.hpp): a read that fails is
// an empty text, never an exception out of a test's polling loop.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "support/files.hpp"
#include "support/temp_dir.hpp"

namespace panoptes::testing {
namespace {

// Opening a directory succeeds and its first read fails (EISDIR), as a read
// of /proc/<pid>/cmdline fails (ESRCH) when the process exits meanwhile: the
// demo test's scan of /proc threw out of the test on that race.
TEST(TestFiles, AReadThatFailsMidwayIsEmptyNotAnException) {
  TempDir dir;
  EXPECT_EQ(slurp(dir.path), "");
  EXPECT_EQ(slurp(dir.path / "absent"), "");
  std::ofstream(dir.path / "f") << "text\n";
  EXPECT_EQ(slurp(dir.path / "f"), "text\n");
}

}  // namespace
}  // namespace panoptes::testing
