// The slot table's duplicate checks through its grid (alarm_node/src/slots.hpp):
// the same answers as a scan of every target, across cell edges and for
// targets that move or go, at a cost that stays linear in a message's size
// however its targets are placed (issue 12: no work that grows faster than
// linear in a message's size).
#include "slots.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

namespace panoptes::alarm {
namespace {

constexpr Nanos kS = kNsPerSecond;

EngineOptions radius(double r) {
  EngineOptions o;
  o.duplicate_radius_m = r;
  return o;
}

Target at(std::uint64_t id, double x, double y) {
  Target t;
  t.id = id;
  t.position = {x, y, 0};
  t.state = TargetState::Confirmed;
  return t;
}

const Slot& bound(SlotTable& table, const Target& t, Nanos now) {
  table.bind(t, now);
  return table[table.present().back()];
}

TEST(AlarmSlots, BornNearAcrossCellEdgesAndNegativeCoordinatesUpToTheRadius) {
  SlotTable table(radius(0.5));
  table.beginStep();
  EXPECT_FALSE(bound(table, at(1, -0.01, 0), 0).born_near);      // alone
  EXPECT_TRUE(bound(table, at(2, 0.30, 0), 0).born_near);        // 0.31 m away, the next cell
  EXPECT_TRUE(bound(table, at(3, -0.01, -0.5), 0).born_near);    // exactly the radius, the cell below
  EXPECT_FALSE(bound(table, at(4, -0.01, 0.52), 0).born_near);   // just beyond it
  EXPECT_FALSE(bound(table, at(5, 2, 2), 0).born_near);
  EXPECT_FALSE(bound(table, at(6, -2.4, -2.4), 0).born_near);
}

TEST(AlarmSlots, TheChecksSeeWhereTargetsAreNowAndNotTheGone) {
  SlotTable table(radius(0.5));
  table.beginStep();
  table.bind(at(1, 0, 0), 0);
  table.bind(at(2, 10, 10), 0);
  table.beginStep();
  table.bind(at(1, 5, 5), kS);  // moved
  EXPECT_FALSE(bound(table, at(3, 0.1, 0), kS).born_near) << "where target 1 was";
  EXPECT_TRUE(bound(table, at(4, 5.2, 5), kS).born_near) << "where target 1 is";
  // Target 2 (absent this step) counts until it is released.
  EXPECT_TRUE(bound(table, at(5, 10.1, 10), kS).born_near);
  table.release(1);  // target 2's slot (the second made) and target 5's (the fifth)
  table.release(4);
  EXPECT_FALSE(bound(table, at(6, 9.9, 10), kS).born_near);
  // The predicate picks which neighbours count (a rule: those with its alarm).
  EXPECT_TRUE(table.anyWithin({5, 5.3}, 0.5, 1000, [](std::size_t) { return true; }));
  EXPECT_FALSE(table.anyWithin({5, 5.3}, 0.5, 1000, [](std::size_t) { return false; }));
}

TEST(AlarmSlots, NoDuplicateChecksWithoutARadius) {
  SlotTable table(radius(0));
  table.beginStep();
  table.bind(at(1, 0, 0), 0);
  EXPECT_FALSE(bound(table, at(2, 0, 0), 0).born_near);
  EXPECT_EQ(table.distanceChecks(), 0u);
}

// 4,096 new targets in one step (the payload checks' bound), packed in
// 1 m^2 or spread over a site, then moved: every check looks at the 3 x 3
// cells around it, each holding at most kCellCapacity targets, where a
// scan would compute 8.4 million distances.
TEST(AlarmSlots, AMessagesChecksStayLinearHoweverItsTargetsArePlaced) {
  constexpr int kN = 4096;
  const std::uint64_t bound_per_target = 9 * SlotTable::kCellCapacity;
  for (const double spread : {1.0, 60.0}) {
    SlotTable table(radius(0.5));
    table.beginStep();
    const int side = 64;
    int near = 0;
    for (int k = 0; k < kN; ++k) {
      const Target t = at(k + 1, spread * (k % side) / side, spread * (k / side) / side);
      near += bound(table, t, 0).born_near ? 1 : 0;
    }
    EXPECT_LE(table.distanceChecks(), bound_per_target * kN) << "spread " << spread;
    // Packed: all but the first are near another; spread 0.94 m apart: none.
    EXPECT_EQ(near, spread == 1.0 ? kN - 1 : 0) << "spread " << spread;
    table.beginStep();
    for (int k = 0; k < kN; ++k) table.bind(at(k + 1, 100 + spread * (k % side) / side, spread * (k / side) / side), kS);
    EXPECT_LE(table.distanceChecks(), bound_per_target * kN) << "moving targets cost no checks";
    EXPECT_EQ(bound(table, at(kN + 1, 100, 0), kS).born_near, true);
    EXPECT_EQ(bound(table, at(kN + 2, 0, 0), kS).born_near, false) << "they all moved away";
  }
}

}  // namespace
}  // namespace panoptes::alarm
