#pragma once
// The rules' ground-plane geometry is the common one (panoptes_geometry).

#include "panoptes/geometry/ground.hpp"

namespace panoptes::alarm {

using geometry::Polygon;
using geometry::Segment;
using geometry::Vec2;

}  // namespace panoptes::alarm
