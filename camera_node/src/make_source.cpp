// makeSource: the FrameSource a Camera config describes.
#include "panoptes/sim/world.hpp"
#include "panoptes/sources/source.hpp"

namespace panoptes::sources {

namespace {

MadeSource fail(const config::Camera& cam, const std::string& why) {
  MadeSource m;
  m.error = "camera '" + cam.id() + "': " + why;
  return m;
}

MadeSource makeSynthetic(const config::Camera& cam, const config::LoadedSite& site) {
  const auto& syn = cam.synthetic();
  config::Scenario scenario;
  if (syn.scenario().empty()) {
    scenario = sim::standardScenario();
  } else {
    const auto path = site.resolve(syn.scenario());
    config::Diagnostics diags;
    const auto text = config::readFile(path, &diags);
    if (!text || !config::parseTextProto(*text, path.string(), &scenario, &diags))
      return fail(cam, "synthetic.scenario: " + diags.str());
  }
  std::string error;
  auto world = sim::World::create(scenario, &error);
  if (!world) return fail(cam, "synthetic.scenario: " + error);
  const std::string which = syn.scenario_camera().empty() ? cam.id() : syn.scenario_camera();
  const auto index = world->cameraIndex(which);
  if (!index) return fail(cam, "synthetic: the scenario has no camera '" + which + "'");
  SyntheticSource::Options o;
  o.camera = *index;
  o.fps = syn.fps();
  o.loop = syn.loop();
  o.realtime = syn.realtime();
  // Cameras rendering one scenario share frame 0's capture time.
  if (syn.start_time_ns() > 0) o.start_ns = syn.start_time_ns();
  MadeSource m;
  m.source = std::make_unique<SyntheticSource>(std::make_shared<const sim::World>(std::move(*world)), o);
  return m;
}

}  // namespace

MadeSource makeSource(const config::Camera& cam, const config::LoadedSite& site) {
  MadeSource m;
  switch (cam.source_case()) {
    case config::Camera::kFile: {
      if (cam.file().path().empty()) return fail(cam, "file.path is empty");
      m.source = std::make_unique<VideoFileSource>(
          VideoFileSource::Options{site.resolve(cam.file().path()), cam.file().loop(), cam.file().realtime()});
      break;
    }
    case config::Camera::kFolder: {
      if (cam.folder().path().empty()) return fail(cam, "folder.path is empty");
      ImageFolderSource::Options o;
      o.path = site.resolve(cam.folder().path());
      o.pattern = cam.folder().pattern();
      o.fps = cam.folder().fps();
      o.loop = cam.folder().loop();
      m.source = std::make_unique<ImageFolderSource>(o);
      break;
    }
    case config::Camera::kCapture: {
      if (cam.capture().url().empty()) return fail(cam, "capture.url is empty");
      CaptureSource::Options o;
      o.url = cam.capture().url();
      o.reconnect_initial_s = cam.capture().reconnect_initial_s();
      o.reconnect_max_s = cam.capture().reconnect_max_s();
      o.read_timeout_s = cam.capture().read_timeout_s();
      o.frozen_after_s = cam.capture().frozen_after_s();
      o.frozen_max_difference = cam.capture().frozen_max_difference();
      m.source = std::make_unique<CaptureSource>(o);
      break;
    }
    case config::Camera::kSynthetic:
      return makeSynthetic(cam, site);
    case config::Camera::SOURCE_NOT_SET:
      return fail(cam, "no source (give one of file, folder, capture, synthetic)");
  }
  // A source that cannot work at all is an error value, not a source.
  if (m.source && m.source->state() == SourceState::kError) return fail(cam, m.source->message());
  return m;
}

}  // namespace panoptes::sources
