#pragma once
// Scene geometry for the tracker: the expected image size of one standing
// person at each foot pixel, from the camera's calibration.

#include "panoptes/geometry/camera_model.hpp"
#include "panoptes/tracker/detection.hpp"

namespace panoptes::tracker {

// A person `height_m` tall and `width_m` wide standing on the ground
// (z = 0) where the foot pixel's ray meets it: the box height is the
// distance from the foot pixel to the projected top of the head, the width
// that of the person's shoulders seen across the viewing direction.
PersonSize personSizeFrom(const geometry::CameraModel& camera, double height_m, double width_m);

}  // namespace panoptes::tracker
