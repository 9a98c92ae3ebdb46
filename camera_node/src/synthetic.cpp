// SyntheticSource: a sim::World camera rendered live.
#include <cmath>

#include "panoptes/sim/world.hpp"
#include "panoptes/sources/source.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::sources {

SyntheticSource::SyntheticSource(std::shared_ptr<const sim::World> world, Options options)
    : world_(std::move(world)), options_(options) {
  fps_ = options_.fps > 0 ? options_.fps : world_->fps();
  start_ns_ = options_.start_ns;
  if (options_.camera >= world_->cameras().size())
    setState(SourceState::kError, "synthetic source: the scenario has no camera index " +
                                      std::to_string(options_.camera));
}

std::string SyntheticSource::describe() const {
  const std::string id = options_.camera < world_->cameras().size() ? world_->cameras()[options_.camera].id() : "?";
  return "synthetic camera '" + id + "' of scenario '" + world_->scenario().name() + "'";
}

std::int64_t SyntheticSource::timeOf(std::uint64_t k) const {
  return frameTimeNs(*start_ns_, static_cast<std::int64_t>(k), fps_);
}

std::optional<std::int64_t> SyntheticSource::nextDueNs() const {
  if (!options_.realtime || !start_ns_) return std::nullopt;
  return timeOf(next_k_);
}

std::optional<int> SyntheticSource::worldFrameOf(std::uint64_t k) const {
  const int frames = world_->frameCount();
  // By time: the source may run at another rate than the scenario.
  std::int64_t wf = static_cast<std::int64_t>(std::floor(static_cast<double>(k) * world_->fps() / fps_ + 1e-9));
  if (wf >= frames) {
    if (!options_.loop) return std::nullopt;
    wf %= frames;
  }
  return static_cast<int>(wf);
}

std::optional<std::int64_t> SyntheticSource::prepareAtNs() const {
  if (!options_.realtime || !start_ns_ || finished() || prepared_k_ == next_k_) return std::nullopt;
  return timeOf(next_k_) - static_cast<std::int64_t>(0.5e9 / fps_);
}

void SyntheticSource::prepare() {
  if (finished() || prepared_k_ == next_k_) return;
  const auto w = worldFrameOf(next_k_);
  prepared_k_ = next_k_;  // also when there is nothing to draw: tried once
  if (!w || world_->inOutage(options_.camera, *w)) {
    prepared_.release();
    return;
  }
  if (prepared_.u != nullptr && prepared_.u->refcount > 1) prepared_.release();
  world_->render(options_.camera, *w, prepared_);
}

std::optional<SourceFrame> SyntheticSource::next(std::int64_t now_ns) {
  if (finished()) return std::nullopt;
  if (!start_ns_) start_ns_ = now_ns;
  // A live camera does not keep what it showed while nobody read it: a
  // node started late, or stalled, goes on at the frame due now rather
  // than sending the missed ones at once with old capture times. Jitter
  // below kMaxLagNs is caught up frame by frame (nothing is skipped).
  constexpr std::int64_t kMaxLagNs = 500'000'000;
  if (options_.realtime && now_ns - timeOf(next_k_) > kMaxLagNs) {
    next_k_ = static_cast<std::uint64_t>(std::floor(static_cast<double>(now_ns - *start_ns_) * fps_ / 1e9));
  }
  const int frames = world_->frameCount();
  // Skip at most one scenario's worth of outage frames per call.
  for (int guard = 0; guard <= frames; ++guard) {
    const auto w = worldFrameOf(next_k_);
    if (!w) {
      setState(SourceState::kEnded, describe() + ": end of scenario after " + std::to_string(next_k_) + " frames");
      return std::nullopt;
    }
    if (world_->inOutage(options_.camera, *w)) {
      setState(SourceState::kOffline, describe() + ": camera outage in the scenario at " +
                                          std::to_string(*w / world_->fps()) + " s");
      ++next_k_;
      return std::nullopt;
    }
    if (prepared_k_ == next_k_ && !prepared_.empty()) {
      std::swap(buffer_, prepared_);  // rendered ahead (prepare)
    } else {
      // Never draw into a buffer a previous frame's holder still uses.
      if (buffer_.u != nullptr && buffer_.u->refcount > 1) buffer_.release();
      world_->render(options_.camera, *w, buffer_);
    }
    prepared_k_ = kNone;
    SourceFrame f;
    f.bgr = buffer_;
    f.scenario_frame = *w;
    const std::uint64_t k = next_k_++;
    return deliver(std::move(f), k, timeOf(k), fps_);
  }
  return std::nullopt;
}

}  // namespace panoptes::sources
