#include "ddsperf.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <sys/wait.h>

#include "child_process.hpp"

namespace panoptes::benchbus {

namespace {

std::vector<std::string> tokens(std::string_view line) {
  std::vector<std::string> out;
  std::istringstream in{std::string(line)};
  for (std::string t; in >> t;) out.push_back(std::move(t));
  return out;
}

std::vector<std::string_view> lines(std::string_view text) {
  std::vector<std::string_view> out;
  while (!text.empty()) {
    const auto nl = text.find('\n');
    out.push_back(text.substr(0, nl));
    if (nl == std::string_view::npos) break;
    text.remove_prefix(nl + 1);
  }
  return out;
}

std::optional<double> number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// "16.370us" -> 16.37, "1.2ms" -> 1200 (microseconds).
std::optional<double> micros(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || !std::isfinite(v)) return std::nullopt;
  const std::string_view unit(end);
  if (unit == "us") return v;
  if (unit == "ns") return v * 1e-3;
  if (unit == "ms") return v * 1e3;
  if (unit == "s") return v * 1e6;
  return std::nullopt;
}

// The token after the first `key` at or after `from`, parsed by `parse`.
template <class Parse>
auto after(const std::vector<std::string>& t, std::string_view key, Parse parse, std::size_t from = 0)
    -> decltype(parse(std::string())) {
  for (std::size_t i = from; i + 1 < t.size(); ++i)
    if (t[i] == key) return parse(t[i + 1]);
  return std::nullopt;
}

std::size_t indexOf(const std::vector<std::string>& t, std::string_view key) {
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] == key) return i;
  return t.size();
}

// CPU time (user + system) of the children reaped so far, ns.
std::int64_t reapedChildrenCpuNs() {
  rusage u{};
  ::getrusage(RUSAGE_CHILDREN, &u);
  auto ns = [](const timeval& t) { return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_usec * 1000; };
  return ns(u.ru_utime) + ns(u.ru_stime);
}

std::string ddsperfArgsNote(const DdsperfSetup& s) { return s.exe + " -i " + std::to_string(s.domain); }

std::unique_ptr<ChildProcess> startDdsperf(const DdsperfSetup& s, std::vector<std::string> args, bool capture,
                                           std::string* error) {
  ChildProcess::Options o;
  o.argv = {s.exe, "-i", std::to_string(s.domain)};
  o.argv.insert(o.argv.end(), args.begin(), args.end());
  o.env = {"CYCLONEDDS_URI=" + s.uri};
  o.capture_stdout = capture;
  return ChildProcess::spawn(o, error);
}

template <class Result>
Result failed(std::string note) {
  Result r;
  r.note = std::move(note);
  return r;
}

std::string fmt(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace

DdsperfLatency parseDdsperfPing(std::string_view output) {
  struct Line {
    double p50, p99;
    std::uint64_t cnt;
    std::optional<double> mean;
  };
  std::vector<Line> found;
  int unreadable = 0;
  for (std::string_view l : lines(output)) {
    const auto t = tokens(l);
    if (indexOf(t, "50%") == t.size()) continue;
    const auto p50 = after(t, "50%", micros), p99 = after(t, "99%", micros), cnt = after(t, "cnt", number);
    if (!p50 || !p99 || !cnt || *cnt <= 0) {
      ++unreadable;
      continue;
    }
    found.push_back({*p50, *p99, static_cast<std::uint64_t>(*cnt), after(t, "mean", micros)});
  }
  DdsperfLatency r;
  for (const auto& f : found) r.all_roundtrips += f.cnt;
  if (found.empty()) {
    r.note = unreadable ? "ddsperf printed latency lines but none could be read"
                        : "ddsperf printed no latency line (no pong matched in time?)";
    return r;
  }
  if (found.size() > 1) found.erase(found.begin());
  double w50 = 0, w99 = 0, busy_us = 0;
  bool have_means = true;
  for (const auto& f : found) {
    w50 += f.p50 * static_cast<double>(f.cnt);
    w99 += f.p99 * static_cast<double>(f.cnt);
    r.roundtrips += f.cnt;
    if (f.mean) busy_us += *f.mean * static_cast<double>(f.cnt);
    else have_means = false;
  }
  if (have_means) r.mean_times_count_per_s = busy_us * 1e-6 / static_cast<double>(found.size());
  r.p50_us = w50 / static_cast<double>(r.roundtrips);
  r.p99_us = w99 / static_cast<double>(r.roundtrips);
  r.lines = static_cast<int>(found.size());
  if (unreadable) r.note = std::to_string(unreadable) + " unreadable line(s) skipped";
  return r;
}

DdsperfThroughput parseDdsperfSub(std::string_view output) {
  struct Interval {
    double rate_ks, mbit;
    std::uint64_t lost;
  };
  std::vector<Interval> data;
  int unreadable = 0;
  for (std::string_view l : lines(output)) {
    const auto t = tokens(l);
    if (indexOf(t, "total") == t.size() || indexOf(t, "delta") == t.size()) continue;
    const auto delta = after(t, "delta", number);
    const std::size_t rate_at = indexOf(t, "rate");
    // "rate 3.91 kS/s 3199.19 Mb/s": value, unit, value, unit.
    if (!delta || rate_at + 4 >= t.size() || t[rate_at + 2] != "kS/s" || t[rate_at + 4] != "Mb/s") {
      ++unreadable;
      continue;
    }
    const auto rate = number(t[rate_at + 1]), mbit = number(t[rate_at + 3]);
    const auto lost = after(t, "lost", number, indexOf(t, "delta"));
    if (!rate || !mbit) {
      ++unreadable;
      continue;
    }
    if (*delta > 0) data.push_back({*rate, *mbit, lost ? static_cast<std::uint64_t>(*lost) : 0});
  }
  DdsperfThroughput r;
  if (data.empty()) {
    r.note = unreadable ? "ddsperf printed rate lines but none could be read"
                        : "ddsperf sub received nothing (no publisher matched in time?)";
    return r;
  }
  for (const auto& d : data) r.lost += d.lost;
  if (data.size() >= 3) {
    data.erase(data.begin());
    data.pop_back();
  } else {
    r.note = "only " + std::to_string(data.size()) + " partial interval(s): rate is a lower bound";
  }
  double ks = 0, mbit = 0;
  for (const auto& d : data) {
    ks += d.rate_ks;
    mbit += d.mbit;
  }
  r.intervals = static_cast<int>(data.size());
  r.samples_per_s = ks * 1000.0 / r.intervals;
  r.mbytes_per_s = mbit / 8.0 / r.intervals;
  if (unreadable) r.note += (r.note.empty() ? "" : "; ") + std::to_string(unreadable) + " unreadable line(s)";
  return r;
}

DdsperfLatency runDdsperfPing(const DdsperfSetup& s, std::size_t size, double seconds) {
  // ddsperf prints its first latency line at 2 s; one more line per second.
  const double d = std::max(2.0, std::ceil(seconds) + 1.0);
  std::string error;
  const std::int64_t cpu0 = reapedChildrenCpuNs();
  auto pong = startDdsperf(s, {"-D", fmt(d + 5), "pong"}, false, &error);
  if (!pong) return failed<DdsperfLatency>("could not start " + s.exe + " pong: " + error);
  auto ping = startDdsperf(s, {"-Qminmatch:1", "-Qinitwait:5", "-D", fmt(d), "ping", "size", std::to_string(size)},
                           true, &error);
  if (!ping) return failed<DdsperfLatency>("could not start " + s.exe + " ping: " + error);
  const std::string& out = ping->readOutput(d + 8);
  ping->stop(1.0);
  pong->stop(1.0);
  DdsperfLatency r = parseDdsperfPing(out);
  if (r.all_roundtrips > 0)
    r.cpu_us_per_roundtrip = static_cast<double>(reapedChildrenCpuNs() - cpu0) * 1e-3 / static_cast<double>(r.all_roundtrips);
  if (!r.p50_us && ping->exited() && WIFEXITED(ping->exitStatus()) && WEXITSTATUS(ping->exitStatus()) != 0)
    r.note += " (" + ddsperfArgsNote(s) + " ping exited with " + std::to_string(WEXITSTATUS(ping->exitStatus())) + ")";
  return r;
}

DdsperfThroughput runDdsperfFlood(const DdsperfSetup& s, std::size_t size, double seconds, int keep_last) {
  // Two extra seconds so that at least one full interval lies inside the run.
  const double d = seconds + 2.0;
  std::string error;
  const std::vector<std::string> history =
      keep_last > 0 ? std::vector<std::string>{"-k", std::to_string(keep_last)} : std::vector<std::string>{"-k", "all"};
  std::vector<std::string> sub_args = history, pub_args = history;
  sub_args.insert(sub_args.end(), {"-1", "-D", fmt(d + 6), "sub"});
  pub_args.insert(pub_args.end(), {"-Qminmatch:1", "-Qinitwait:5", "-D", fmt(d), "pub", "size", std::to_string(size)});
  auto sub = startDdsperf(s, sub_args, true, &error);
  if (!sub) return failed<DdsperfThroughput>("could not start " + s.exe + " sub: " + error);
  auto pub = startDdsperf(s, pub_args, false, &error);
  if (!pub) return failed<DdsperfThroughput>("could not start " + s.exe + " pub: " + error);
  pub->waitExit(d + 7);
  pub->stop(1.0);
  sub->readOutput(1.2);  // one more per-second line after the publisher stopped
  sub->stop(1.0);        // SIGTERM: ddsperf flushes its output and exits
  const std::string& out = sub->readOutput(1.0);
  return parseDdsperfSub(out);
}

}  // namespace panoptes::benchbus
