#pragma once
// Cyclone DDS's own ddsperf (Debian cyclonedds-tools) as the baseline of
// bench_bus: running it against its pong / sub peer and reading its output.
//
// ddsperf 0.10 prints, once a second:
//   ping: "[pid] 2.000  host:pid size 100 mean 34.6us min 13.3us 50% 16.3us
//          90% 19.0us 99% 876.9us max 3961.6us cnt 14333"
//          (round trip / 2: ddsperf halves its round trips; mean x cnt is
//          half the interval when one ping is always in flight)
//   sub:  "[pid] 2.000  size 102400 total 6111 lost 0 delta 3905 lost 0 rate
//          3.91 kS/s 3199.19 Mb/s (0.61 kS/s 500.65 Mb/s)"
// The parsers take what they find and say what is missing; they never throw.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace panoptes::benchbus {

struct DdsperfLatency {
  std::optional<double> p50_us;  // round trip / 2, microseconds
  std::optional<double> p99_us;
  std::uint64_t roundtrips = 0;  // in the lines used
  int lines = 0;                 // per-second lines used
  // Sum of mean x cnt over the lines used, per second of them: 0.5 when
  // the figures are half round trips and a ping was always in flight.
  std::optional<double> mean_times_count_per_s;
  std::uint64_t all_roundtrips = 0;  // in every line, the first one too
  // CPU of the ping and the pong process (user + system) per round trip.
  std::optional<double> cpu_us_per_roundtrip;
  std::string note;              // why a figure is missing, or how it was taken
};

struct DdsperfThroughput {
  std::optional<double> samples_per_s;  // received at the subscriber
  std::optional<double> mbytes_per_s;   // MB/s (ddsperf's Mb/s / 8), its sample size
  std::uint64_t lost = 0;
  int intervals = 0;  // per-second intervals used
  std::string note;
};

// Percentiles: the count-weighted mean of the per-second lines, without the
// first line when there are more (it holds discovery and warm-up).
DdsperfLatency parseDdsperfPing(std::string_view output);
// Rate: the mean of the per-second intervals that carried data, without the
// first and the last when there are three or more (they are partial: the
// publisher starts and stops inside them).
DdsperfThroughput parseDdsperfSub(std::string_view output);

struct DdsperfSetup {
  std::string exe = "/usr/bin/ddsperf";
  std::string uri;  // CYCLONEDDS_URI for both processes (file://...)
  std::uint32_t domain = 77;
};

// `ddsperf -D D ping size N` against `ddsperf pong` (reliable keep-last-1).
DdsperfLatency runDdsperfPing(const DdsperfSetup& setup, std::size_t size, double seconds);
// `ddsperf -k K -D D pub size N` (reliable, as fast as possible) against
// `ddsperf -k K sub`; K = keep_last, or keep-all (ddsperf's default) when 0.
DdsperfThroughput runDdsperfFlood(const DdsperfSetup& setup, std::size_t size, double seconds, int keep_last);

}  // namespace panoptes::benchbus
