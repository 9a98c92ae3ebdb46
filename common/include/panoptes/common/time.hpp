#pragma once
// Time helpers. Capture times are ns since the Unix epoch on the camera
// host's (or simulator's) clock; durations are measured on the steady clock.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace panoptes {

using Nanos = std::int64_t;
constexpr Nanos kNsPerSecond = 1'000'000'000;
constexpr Nanos kNsPerMs = 1'000'000;

Nanos wallNs();     // system clock, ns since the Unix epoch
Nanos steadyNs();   // steady clock, ns since an arbitrary start
// The one conversion between seconds (double) and ns: to the nearest ns,
// so that a value written in seconds comes back as the ns it came from.
inline double toSeconds(Nanos ns) { return static_cast<double>(ns) * 1e-9; }
inline double toMs(Nanos ns) { return static_cast<double>(ns) * 1e-6; }
inline Nanos fromSeconds(double s) { return static_cast<Nanos>(std::llround(s * 1e9)); }
// Capture time of frame k of a stream that started at `start` (ns) at `fps`:
// every camera of a scenario gives frame k the same time.
inline Nanos frameTimeNs(Nanos start, std::int64_t k, double fps) {
  return start + static_cast<Nanos>(std::llround(static_cast<double>(k) * 1e9 / fps));
}
// "2026-12-13T09:46:25.123Z"
std::string formatIso(Nanos wall_ns);

// Events per second over a sliding window.
class RateMeter {
 public:
  explicit RateMeter(double window_s = 2.0) : window_(fromSeconds(window_s)) {}
  void tick(Nanos now_ns, std::uint64_t n = 1);
  double rate(Nanos now_ns);
  std::uint64_t total() const { return total_; }

 private:
  Nanos window_;
  std::deque<std::pair<Nanos, std::uint64_t>> events_;
  std::uint64_t total_ = 0;
};

// Percentile p in [0, 100] of `values`, linear between ranks (the method
// numpy calls "linear"); 0 when empty. The one percentile of the project.
double percentile(std::vector<double> values, double p);

// Percentiles of the values added since the last reset (bounded reservoir).
class Percentiles {
 public:
  explicit Percentiles(std::size_t capacity = 4096) : capacity_(capacity) {}
  void add(double v);
  // p in [0, 100]; 0 when empty.
  double percentile(double p) const;
  std::size_t count() const { return values_.size(); }
  void reset() { values_.clear(); seen_ = 0; }

 private:
  std::size_t capacity_;
  std::size_t seen_ = 0;
  std::vector<double> values_;
};

// Where a loop's time goes: for each named stage the durations it took
// (steady clock): the mean over every lap since the last reset, p50 and p99
// over the last `capacity`. Cheap enough for a node's frame path (a store
// per stage); not thread-safe.
//   StageProfile p({"decode", "track"});
//   const Nanos t0 = steadyNs(); ...; p.add(0, steadyNs() - t0);
class StageProfile {
 public:
  struct Figures {
    std::string name;
    std::size_t count = 0;  // laps measured since the last reset
    double mean_us = 0, p50_us = 0, p99_us = 0;
  };
  explicit StageProfile(std::vector<std::string> names, std::size_t capacity = 4096);
  void add(std::size_t stage, Nanos ns);
  std::vector<Figures> figures() const;  // one per stage, in the order named
  const std::vector<std::string>& names() const { return names_; }
  void reset();

 private:
  std::vector<std::string> names_;
  std::vector<Percentiles> us_;
  std::vector<double> sum_us_;
  std::vector<std::size_t> count_;
};

}  // namespace panoptes
