#include "panoptes/console/settings.hpp"

namespace panoptes::console {

namespace {
constexpr double kDefaultCameraTimeoutS = 3.0;
}

Nanos Settings::timeoutOf(const std::string& camera) const {
  const auto it = camera_timeout.find(camera);
  return it != camera_timeout.end() ? it->second : fromSeconds(kDefaultCameraTimeoutS);
}

Settings settingsFrom(const config::Site& site) {
  Settings s;
  const auto& k = site.console();
  for (const auto& c : site.cameras()) {
    if (!c.enabled()) continue;
    s.cameras.push_back(c.id());
    double timeout = kDefaultCameraTimeoutS;
    if (k.has_camera_timeout_s()) {
      timeout = k.camera_timeout_s();
    } else {
      // A rule for this camera wins over one for every camera.
      bool specific = false;
      for (const auto& r : site.rules()) {
        if (r.kind() != config::RULE_CAMERA_HEALTH) continue;
        if (r.camera() == c.id()) {
          timeout = r.timeout_s();
          specific = true;
        } else if (r.camera().empty() && !specific) {
          timeout = r.timeout_s();
        }
      }
    }
    s.camera_timeout[c.id()] = fromSeconds(timeout);
  }
  if (k.expected_nodes_size() > 0) {
    s.expected_nodes.assign(k.expected_nodes().begin(), k.expected_nodes().end());
  } else {
    s.expected_nodes = {"fusion", "alarm"};
    for (const auto& id : s.cameras) {
      s.expected_nodes.push_back("camera-" + id);
      s.expected_nodes.push_back("tracker-" + id);
    }
  }
  s.path_window = fromSeconds(k.path_s());
  s.recent_alarms = k.recent_alarms();
  s.status_period = fromSeconds(site.status_period_s());
  s.frozen_check = k.frozen_check();
  s.jpeg_max_fps = k.jpeg_max_fps();
  s.jpeg_quality = static_cast<int>(k.jpeg_quality());
  return s;
}

}  // namespace panoptes::console
