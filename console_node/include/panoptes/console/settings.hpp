#pragma once
// The console's settings: the site's `console` section with its defaults
// resolved (idl/panoptes/config/console.proto), and what the console needs
// of the rest of the site (cameras and their timeouts, expected nodes).

#include <map>
#include <string>
#include <vector>

#include "panoptes/common/time.hpp"
#include "panoptes/config/site.pb.h"

namespace panoptes::console {

struct Settings {
  std::vector<std::string> cameras;              // the site's enabled cameras, in site order
  std::map<std::string, Nanos> camera_timeout;   // per camera: down or frozen after this long
  std::vector<std::string> expected_nodes;       // for /readyz
  Nanos path_window = 10 * kNsPerSecond;         // path kept per target
  std::size_t recent_alarms = 200;               // cleared alarms kept
  Nanos status_period = kNsPerSecond;            // the site's status_period_s
  bool frozen_check = true;
  double jpeg_max_fps = 5;
  int jpeg_quality = 70;

  Nanos timeoutOf(const std::string& camera) const;
};

// From the site: each camera's timeout is console.camera_timeout_s, else the
// timeout_s of the camera-health rule naming it (or naming no camera), else 3 s.
Settings settingsFrom(const config::Site& site);

}  // namespace panoptes::console
