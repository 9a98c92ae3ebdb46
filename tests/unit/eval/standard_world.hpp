#pragma once
// The standard scenario's world, built once for the eval tests. A world
// that cannot be built throws, which gtest reports as the test's failure.

#include <stdexcept>
#include <string>

#include "panoptes/sim/world.hpp"

namespace panoptes::eval {

inline const sim::World& world() {
  static const sim::World w = [] {
    std::string error;
    auto made = sim::World::create(sim::standardScenario(), &error);
    if (!made) throw std::runtime_error("standard scenario: " + error);
    return std::move(*made);
  }();
  return w;
}

}  // namespace panoptes::eval
