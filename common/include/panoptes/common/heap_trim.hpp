#pragma once
// A node that keeps freed heap for speed (the tracker: glibc's mmap and trim
// thresholds raised, so that large blocks freed are reused rather than
// mapped afresh and touched again) holds, after a backlog, the memory of
// every frame that waited: its RSS becomes the high-water mark of its load.
// BacklogTrim says when to give that memory back: once a backlog has
// drained and the queue stayed short for a while, the node trims its heap
// (trimFreedHeap, between frames), so that its RSS follows its working set
// and not the worst burst it ever saw.

#include <cstddef>

#include "panoptes/common/time.hpp"

namespace panoptes {

class BacklogTrim {
 public:
  struct Options {
    std::size_t backlog = 3;         // items waiting that make a backlog
    Nanos calm_ns = 10 * kNsPerSecond;  // then at most one waiting this long
  };
  BacklogTrim() = default;
  explicit BacklogTrim(Options o) : o_(o) {}

  // `waiting`: what is queued now (after the worker took its item, or when
  // its wait timed out), at steady time `now`. True once per drained
  // backlog: the moment to trim.
  bool observe(std::size_t waiting, Nanos now) {
    if (waiting >= o_.backlog) {
      pending_ = true;
      calm_since_ = -1;
      return false;
    }
    if (!pending_) return false;
    if (waiting > 1) {
      calm_since_ = -1;
      return false;
    }
    if (calm_since_ < 0) calm_since_ = now;
    if (now - calm_since_ < o_.calm_ns) return false;
    pending_ = false;
    calm_since_ = -1;
    return true;
  }
  bool pending() const { return pending_; }

 private:
  Options o_;
  bool pending_ = false;
  Nanos calm_since_ = -1;
};

// Returns the heap's free pages to the system (glibc malloc_trim over every
// arena, whatever the trim threshold). True when some memory was released.
bool trimFreedHeap();

}  // namespace panoptes
