#pragma once
// The layout of a look's histograms (appearance.hpp), without OpenCV: what
// the bus's payload checks need to know of a Track2D.appearance.
#include <cstddef>

namespace panoptes::appearance {

inline constexpr int kHueBins = 8, kSatBins = 4;
inline constexpr std::size_t kBins = kHueBins * kSatBins;

}  // namespace panoptes::appearance
