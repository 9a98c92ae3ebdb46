#pragma once
// A node that keeps freed heap for speed (the tracker: glibc's mmap and trim
// thresholds raised, so that large blocks freed are reused rather than
// mapped afresh and touched again) holds, after a backlog, the memory of
// every frame that waited: its RSS becomes the high-water mark of its load.
// HeapTrim says when to give that memory back: once a backlog has drained
// and the queue stayed short for a while, and, whatever the load did, every
// `period` while the queue is short. The node trims its heap then
// (trimFreedHeap, between frames), so that its RSS follows its working set
// and not the worst burst it ever saw: a backlog of two frames, or the
// middleware's own bursts, leave freed pages too (bench_soak, an hour:
// one tracker of four held 2.6 MiB more with the backlog rule alone).

#include <cstddef>

#include "panoptes/common/time.hpp"

namespace panoptes {

class HeapTrim {
 public:
  struct Options {
    std::size_t backlog = 3;             // items waiting that make a backlog
    Nanos calm_ns = 10 * kNsPerSecond;   // then at most one waiting this long
    Nanos period_ns = 60 * kNsPerSecond; // and at most this long between trims (0: no periodic trim)
  };
  HeapTrim() = default;
  explicit HeapTrim(Options o) : o_(o) {}

  // `waiting`: what is queued now (after the worker took its item, or when
  // its wait timed out), at steady time `now`. True when it is the moment
  // to trim: once per drained backlog, and when a period has passed since
  // the last trim (or the first call) and at most one item is waiting.
  bool observe(std::size_t waiting, Nanos now) {
    if (last_trim_ < 0) last_trim_ = now;
    if (waiting >= o_.backlog) {
      pending_ = true;
      calm_since_ = -1;
      return false;
    }
    if (waiting > 1) {
      calm_since_ = -1;
      return false;
    }
    if (pending_) {
      if (calm_since_ < 0) calm_since_ = now;
      if (now - calm_since_ >= o_.calm_ns) return trimmed(now);
    }
    if (o_.period_ns > 0 && now - last_trim_ >= o_.period_ns) return trimmed(now);
    return false;
  }
  bool pending() const { return pending_; }

 private:
  bool trimmed(Nanos now) {
    pending_ = false;
    calm_since_ = -1;
    last_trim_ = now;
    return true;
  }

  Options o_;
  bool pending_ = false;
  Nanos calm_since_ = -1;
  Nanos last_trim_ = -1;
};

// Returns the heap's free pages to the system (glibc malloc_trim over every
// arena, whatever the trim threshold). True when some memory was released.
bool trimFreedHeap();

}  // namespace panoptes
