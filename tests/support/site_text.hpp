#pragma once
// Site-file text the benches append to a generated site, and that tests
// write sites of.
#include <sstream>
#include <string>

#include "panoptes/config/site.pb.h"

namespace panoptes::testing {

// The standard scenario's cam1 (640x480, calibrated), its video file a
// placeholder: a site of one camera for a node under test.
inline constexpr const char* kStandardCam1 = R"(
cameras {
  id: "cam1" file { path: "unused.avi" }
  calibration {
    intrinsics { fx: 395.16709009121649 fy: 395.16709009121649 cx: 319.5 cy: 239.5 distortion: [-0.06, 0.012, 0, 0] width: 640 height: 480 }
    extrinsics { rvec: [1.9705208277526582, -0.993887807464237, 0.53295303048019549] tvec: [-0.16782806430601532, 2.5461028079068129, 3.0346654234693378] }
  }
}
)";

// A zone 1 m beyond the site's area on every side and a zone-intrusion rule
// over it (text format): every target in the area raises an alarm, updated
// each second while it stays, cleared when it leaves. `id` names both
// ("<id>" and "r_<id>").
inline std::string wholeAreaRule(const config::Site& site, const std::string& id) {
  const double x0 = site.area_min_x() - 1, y0 = site.area_min_y() - 1;
  const double x1 = site.area_max_x() + 1, y1 = site.area_max_y() + 1;
  std::ostringstream s;
  s << "zones { id: \"" << id << "\" name: \"whole area\" points { x: " << x0 << " y: " << y0 << " } points { x: " << x1
    << " y: " << y0 << " } points { x: " << x1 << " y: " << y1 << " } points { x: " << x0 << " y: " << y1 << " } }\n"
    << "rules { id: \"r_" << id << "\" kind: RULE_ZONE_INTRUSION zone: \"" << id << "\" }\n";
  return s.str();
}

}  // namespace panoptes::testing
