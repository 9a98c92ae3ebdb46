#pragma once
// A property a harness asserts: on failure, say which and abort, so
// libFuzzer records the input as a crash.
#include <cstdio>
#include <cstdlib>

#include <google/protobuf/stubs/logging.h>

#define FUZZ_CHECK(cond)                                                              \
  do {                                                                                \
    if (!(cond)) {                                                                    \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                   \
    }                                                                                 \
  } while (0)

namespace panoptes::fuzz {
// protobuf logs what it refuses (invalid UTF-8 in a string field, a bad
// text-format token) to stderr besides returning the error; the harnesses
// check the returned errors, and the log would slow every run down.
inline const bool kQuietProtobuf = [] {
  google::protobuf::SetLogHandler(nullptr);
  return true;
}();
}  // namespace panoptes::fuzz
