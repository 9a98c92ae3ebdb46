#pragma once
// The slot table: every live target of the alarm core, each at a slot
// index that every rule's per-target state shares (a rule keeps a vector
// by slot). A target's slot is freed when it is gone (deleted, or absent
// longer than EngineOptions::absent_grace_s) and reused by a later one.

#include <cstdint>
#include <deque>
#include <limits>
#include <string>
#include <unordered_map>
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

  std::size_t size() const { return slots_.size(); }
  const Slot& operator[](std::size_t i) const { return slots_[i]; }
  const std::vector<std::size_t>& present() const { return present_; }  // in the order given
  const std::vector<std::size_t>& gone() const { return gone_; }        // deleted or vanished in this step

 private:
  std::size_t slotFor(std::uint64_t id);

  EngineOptions options_;
  std::vector<Slot> slots_;
  std::vector<std::size_t> free_;
  std::unordered_map<std::uint64_t, std::size_t> slot_of_;
  std::vector<std::size_t> present_;
  std::vector<std::size_t> gone_;
  std::uint64_t epoch_ = 0;
};

}  // namespace panoptes::alarm
