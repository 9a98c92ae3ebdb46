#include "panoptes/common/time.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>

namespace panoptes {

Nanos wallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Nanos steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string formatIso(Nanos wall_ns) {
  const std::time_t secs = static_cast<std::time_t>(wall_ns / kNsPerSecond);
  const long ms = static_cast<long>((wall_ns % kNsPerSecond) / kNsPerMs);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[64];
  std::snprintf(out, sizeof out, "%.*s.%03ldZ", static_cast<int>(n), buf, ms);
  return out;
}

void RateMeter::tick(Nanos now_ns, std::uint64_t n) {
  events_.emplace_back(now_ns, n);
  total_ += n;
  while (!events_.empty() && events_.front().first < now_ns - window_) events_.pop_front();
}

double RateMeter::rate(Nanos now_ns) {
  while (!events_.empty() && events_.front().first < now_ns - window_) events_.pop_front();
  std::uint64_t n = 0;
  for (const auto& e : events_) n += e.second;
  return static_cast<double>(n) / toSeconds(window_);
}

void Percentiles::add(double v) {
  ++seen_;
  if (values_.size() < capacity_) {
    values_.push_back(v);
    return;
  }
  // Deterministic reservoir: overwrite in round-robin order so the window
  // holds the most recent `capacity_` values.
  values_[seen_ % capacity_] = v;
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const auto hi = std::min(lo + 1, values.size() - 1);
  const double frac = rank - static_cast<double>(lo);
  return values[lo] * (1.0 - frac) + values[hi] * frac;
}

double Percentiles::percentile(double p) const { return panoptes::percentile(values_, p); }

StageProfile::StageProfile(std::vector<std::string> names, std::size_t capacity)
    : names_(std::move(names)),
      us_(names_.size(), Percentiles(capacity)),
      sum_us_(names_.size(), 0.0),
      count_(names_.size(), 0) {}

void StageProfile::add(std::size_t stage, Nanos ns) {
  if (stage >= names_.size()) return;
  const double us = static_cast<double>(ns) * 1e-3;
  us_[stage].add(us);
  sum_us_[stage] += us;
  ++count_[stage];
}

std::vector<StageProfile::Figures> StageProfile::figures() const {
  std::vector<Figures> out;
  out.reserve(names_.size());
  for (std::size_t i = 0; i < names_.size(); ++i) {
    out.push_back({names_[i], count_[i], count_[i] ? sum_us_[i] / static_cast<double>(count_[i]) : 0.0,
                   us_[i].percentile(50), us_[i].percentile(99)});
  }
  return out;
}

void StageProfile::reset() {
  for (auto& p : us_) p.reset();
  std::fill(sum_us_.begin(), sum_us_.end(), 0.0);
  std::fill(count_.begin(), count_.end(), 0);
}

}  // namespace panoptes
