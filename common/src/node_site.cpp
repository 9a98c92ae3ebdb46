// The node's site (--config), camera (--camera) and id (--node-id), checked
// against what its spec requires.
#include "node_setup.hpp"

namespace panoptes::node_setup {

std::optional<NodeSite> loadNodeSite(const Flags& flags, const NodeSpec& spec, std::ostream& err) {
  const std::string& program = flags.program();
  NodeSite out;
  if (flags.isSet("config")) {
    config::LoadResult r = config::loadSite(flags.get("config"));
    if (!r.ok()) {
      err << program << ": bad config:\n" << r.errors.str();
      return std::nullopt;
    }
    out.site = std::move(r.site);
  } else if (spec.needs_config) {
    err << program << ": --config FILE is required (see --help)\n";
    return std::nullopt;
  }
  out.camera = flags.get("camera");
  if (spec.needs_camera && out.camera.empty()) {
    err << program << ": --camera ID is required (see --help)\n";
    return std::nullopt;
  }
  if (!out.camera.empty() && out.site && !config::findCamera(out.site->site, out.camera)) {
    err << program << ": camera '" << out.camera << "' is not in " << out.site->file.string() << "\n";
    return std::nullopt;
  }
  out.node_id = flags.get("node-id");
  if (out.node_id.empty()) out.node_id = out.camera.empty() ? spec.role : spec.role + "-" + out.camera;
  return out;
}

}  // namespace panoptes::node_setup
