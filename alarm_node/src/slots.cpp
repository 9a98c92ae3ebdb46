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
    s.born_near = anyWithin(s.pos, options_.duplicate_radius_m, i, [&](std::size_t k) { return slots_[k].epoch != 0; });
  }
  place(i);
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
  unplace(i);
  slot_of_.erase(slots_[i].id);
  slots_[i] = Slot{};
  free_.push_back(i);
}

std::pair<std::int64_t, std::int64_t> SlotTable::cellOf(Vec2 p) const {
  // Positions are finite (the payload checks); far ones share the edge cells.
  auto index = [&](double v) {
    const double c = std::floor(v / options_.duplicate_radius_m);
    return static_cast<std::int64_t>(std::clamp(c, -1e9, 1e9));
  };
  return {index(p.x), index(p.y)};
}

void SlotTable::place(std::size_t i) {
  if (options_.duplicate_radius_m <= 0) return;
  const auto [cx, cy] = cellOf(slots_[i].pos);
  const std::uint64_t key = cellKey(cx, cy);
  if (slots_[i].indexed && slots_[i].cell == key) return;
  unplace(i);
  std::vector<std::size_t>& cell = cells_[key];
  if (cell.size() >= kCellCapacity) return;  // denser than people stand: not seen by the checks
  slots_[i].cell = key;
  slots_[i].in_cell = static_cast<std::uint32_t>(cell.size());
  slots_[i].indexed = true;
  cell.push_back(i);
}

void SlotTable::unplace(std::size_t i) {
  Slot& s = slots_[i];
  if (!s.indexed) return;
  const auto found = cells_.find(s.cell);
  std::vector<std::size_t>& cell = found->second;
  const std::size_t last = cell.back();
  cell[s.in_cell] = last;
  slots_[last].in_cell = s.in_cell;
  cell.pop_back();
  if (cell.empty()) cells_.erase(found);
  s.indexed = false;
}

}  // namespace panoptes::alarm
