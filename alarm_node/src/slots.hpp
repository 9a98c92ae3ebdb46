#pragma once
// The slot table: every live target of the alarm core, each at a slot
// index that every rule's per-target state shares (a rule keeps a vector
// by slot). A target's slot is freed when it is gone (deleted, or absent
// longer than EngineOptions::absent_grace_s) and reused by a later one.
//
// The duplicate checks (a new target born within duplicate_radius_m of
// another; a rule's alarm already held near it) ask which targets are near
// a point. A grid of cells one radius wide answers from the 3 x 3 cells
// around it, and holds at most kCellCapacity targets a cell (people do not
// stand that densely: 32 in 0.25 m^2 at the default radius), so that a
// message of n targets costs O(n) however they are placed, not a scan of
// every target for each one.

#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "panoptes/alarm/engine.hpp"
#include "panoptes/alarm/geometry.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::alarm {

constexpr Nanos kNever = std::numeric_limits<Nanos>::min();

// A live target.
struct Slot {
  bool used = false;
  std::uint64_t id = 0;
  Vec2 pos;                      // on the ground
  Vec2 prev_pos;                 // at its previous step
  bool has_prev = false;
  Vec3 position;
  Vec3 velocity;
  std::vector<std::string> cameras;
  Nanos last_seen = 0;
  Nanos first_seen = 0;          // fusion's first_seen_ns, or the first step here
  bool measured = true;          // CONFIRMED in its last step (not COASTING)
  bool born_near = false;        // first seen within duplicate_radius_m of another target
  std::uint64_t epoch = 0;       // step number it was last given in
  bool gone = false;             // deleted or vanished in this step
  std::deque<Vec3> path;         // recent positions, one per path_spacing_s
  Nanos last_path_ns = kNever;
  std::uint64_t cell = 0;        // its grid cell, when indexed
  std::uint32_t in_cell = 0;     // its place in that cell's list
  bool indexed = false;
};

class SlotTable {
 public:
  explicit SlotTable(const EngineOptions& options) : options_(options) {}

  // A new step (a tick too): the last step's present and gone lists go.
  void beginStep();
  // A non-tentative target of this step: present, or gone if DELETED. The
  // same id twice in one step: the last one counts.
  void bind(const Target& target, Nanos t);
  // Targets not given for longer than `grace`: gone.
  void sweepAbsent(Nanos t, Nanos grace);
  // Frees the slot of a gone target.
  void release(std::size_t i);

  // Whether a used slot other than `except` for which pred(index) holds
  // lies within `radius` (at most duplicate_radius_m) of `p`; only the
  // indexed ones (all but those of an overfull cell) are seen.
  template <class Pred>
  bool anyWithin(Vec2 p, double radius, std::size_t except, Pred pred) const {
    if (options_.duplicate_radius_m <= 0) return false;
    const auto [cx, cy] = cellOf(p);
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const auto found = cells_.find(cellKey(cx + dx, cy + dy));
        if (found == cells_.end()) continue;
        for (const std::size_t k : found->second) {
          ++distance_checks_;
          const Slot& o = slots_[k];
          if (k != except && pred(k) && std::hypot(o.pos.x - p.x, o.pos.y - p.y) <= radius) return true;
        }
      }
    return false;
  }
  static constexpr std::size_t kCellCapacity = 32;
  // Distances computed by anyWithin so far (what the grid bounds; tests).
  std::uint64_t distanceChecks() const { return distance_checks_; }

  std::size_t size() const { return slots_.size(); }
  const Slot& operator[](std::size_t i) const { return slots_[i]; }
  const std::vector<std::size_t>& present() const { return present_; }  // in the order given
  const std::vector<std::size_t>& gone() const { return gone_; }        // deleted or vanished in this step

 private:
  std::size_t slotFor(std::uint64_t id);
  std::pair<std::int64_t, std::int64_t> cellOf(Vec2 p) const;
  static std::uint64_t cellKey(std::int64_t x, std::int64_t y) {
    return (static_cast<std::uint64_t>(x) << 32) ^ (static_cast<std::uint64_t>(y) & 0xffffffffu);
  }
  void place(std::size_t i);    // into the cell of its pos
  void unplace(std::size_t i);

  EngineOptions options_;
  std::vector<Slot> slots_;
  std::vector<std::size_t> free_;
  std::unordered_map<std::uint64_t, std::size_t> slot_of_;
  std::vector<std::size_t> present_;
  std::vector<std::size_t> gone_;
  std::uint64_t epoch_ = 0;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells_;
  mutable std::uint64_t distance_checks_ = 0;
};

}  // namespace panoptes::alarm
