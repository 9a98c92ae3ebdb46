#pragma once
// Site-file text the benches append to a generated site.
#include <sstream>
#include <string>

#include "panoptes/config/site.pb.h"

namespace panoptes::testing {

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
