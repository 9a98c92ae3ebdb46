#pragma once
// A look of one colour for tests of the appearance library and of fusion:
// all of the upper body in hue bin `upper_hue`, all of the lower in
// `lower_hue`, saturation bin 3.

#include "panoptes/appearance/appearance.hpp"

namespace panoptes::testing {

inline appearance::Appearance look(int upper_hue, int lower_hue, float weight = 1) {
  appearance::Appearance a;
  a.upper.assign(appearance::kBins, 0);
  a.lower.assign(appearance::kBins, 0);
  a.upper[static_cast<std::size_t>(upper_hue * appearance::kSatBins + 3)] = 1;
  a.lower[static_cast<std::size_t>(lower_hue * appearance::kSatBins + 3)] = 1;
  a.weight = weight;
  return a;
}

}  // namespace panoptes::testing
