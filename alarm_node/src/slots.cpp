#include "slots.hpp"

#include <algorithm>
#include <cmath>

namespace panoptes::alarm {

void SlotTable::beginStep() {
  ++epoch_;
  present_.clear();
  gone_.clear();
}

std::size_t SlotTable::slotFor(std::uint64_t id) {
  const auto found = slot_of_.find(id);
  if (found != slot_of_.end()) return found->second;
  std::size_t i;
  if (!free_.empty()) {
    i = free_.back();
    free_.pop_back();
  } else {
    i = slots_.size();
    slots_.emplace_back();
  }
  slots_[i] = Slot{};
  slots_[i].used = true;
  slots_[i].id = id;
  slot_of_.emplace(id, i);
  return i;
}

void SlotTable::bind(const Target& target, Nanos t) {
  const std::size_t i = slotFor(target.id);
  Slot& s = slots_[i];
  s.has_prev = s.epoch != 0;
  s.prev_pos = s.pos;
  s.pos = {target.position.x, target.position.y};
  s.position = target.position;
  s.velocity = target.velocity;
  s.cameras = target.cameras;
  s.last_seen = t;
  if (s.epoch == 0) {
    s.first_seen = target.first_seen_ns > 0 ? std::min<Nanos>(target.first_seen_ns, t) : t;
    const double radius = options_.duplicate_radius_m;
    for (std::size_t k = 0; radius > 0 && k < slots_.size() && !s.born_near; ++k) {
      s.born_near = k != i && slots_[k].used && slots_[k].epoch != 0 &&
                    std::hypot(slots_[k].pos.x - s.pos.x, slots_[k].pos.y - s.pos.y) <= radius;
    }
  }
  s.measured = target.state != TargetState::Coasting;
  if (s.epoch == epoch_) {  // the same id twice in one step: keep the last
    present_.erase(std::remove(present_.begin(), present_.end(), i), present_.end());
  }
  s.epoch = epoch_;
  if (s.last_path_ns == kNever || t - s.last_path_ns >= fromSeconds(options_.path_spacing_s)) {
    s.path.push_back(target.position);
    while (static_cast<int>(s.path.size()) > options_.path_length) s.path.pop_front();
    s.last_path_ns = t;
  }
  if (target.state == TargetState::Deleted) {
    s.gone = true;
    gone_.push_back(i);
  } else {
    present_.push_back(i);
  }
}

void SlotTable::sweepAbsent(Nanos t, Nanos grace) {
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    Slot& s = slots_[i];
    if (s.used && !s.gone && s.epoch != epoch_ && t - s.last_seen > grace) {
      s.gone = true;
      gone_.push_back(i);
    }
  }
}

void SlotTable::release(std::size_t i) {
  slot_of_.erase(slots_[i].id);
  slots_[i] = Slot{};
  free_.push_back(i);
}

}  // namespace panoptes::alarm
