// panoptes_site: the site file of a synthetic scenario, for running the
// system live on it. Writes the scenario's site with the exact calibration
// the simulator uses, and every camera rendering the scenario live from a
// shared start time (so all cameras' capture times agree).
//
//   panoptes_site --standard --out site.pbtxt [--start-in 3] [--dds-vendor fastdds]
//   panoptes_site --scenario deploy/scenarios/standard.pbtxt --out site.pbtxt
#include <filesystem>
#include <fstream>
#include <iostream>

#include <google/protobuf/text_format.h>

#include "panoptes/common/config.hpp"
#include "panoptes/common/flags.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"

int main(int argc, char** argv) {
  using namespace panoptes;
  Flags flags("panoptes_site", "Write the site file of a synthetic scenario (cameras render it live).");
  flags.flag("standard", "the built-in standard scenario")
      .option("scenario", "FILE", "a scenario file (panoptes.config.Scenario, text format)")
      .option("out", "FILE", "where to write the site (text format)")
      .option("start-in", "SECONDS", "scenario frame 0 is captured this long from now", "3")
      .option("start-ns", "NS", "scenario frame 0 capture time, ns since the epoch (overrides --start-in)")
      .option("sink-jsonl", "FILE", "add a JSON-lines alarm sink writing to FILE")
      .option("data-dir", "DIR", "the site's data_dir: where the alarm node keeps its sinks' outboxes "
              "(relative to the site file)", ".")
      .flag("no-log-sink", "do not add a log sink")
      .flag("loop", "the cameras play the scenario again from its start when it ends (a soak run)")
      .flag("snapshots", "every rule about targets attaches a JPEG snapshot of the target (snapshot: true)");
  switch (flags.parse(argc, argv, std::cout, std::cerr)) {
    case Flags::Outcome::Help: return 0;
    case Flags::Outcome::Error: return 2;
    case Flags::Outcome::Ok: break;
  }
  if (flags.isSet("standard") == flags.isSet("scenario") || flags.get("out").empty()) {
    std::cerr << "panoptes_site: give --out FILE and one of --standard or --scenario FILE\n";
    return 2;
  }
  config::Scenario scenario;
  std::string scenario_ref;  // what the synthetic sources name ("" = built-in standard)
  if (flags.isSet("scenario")) {
    const std::filesystem::path path = flags.get("scenario");
    config::Diagnostics diags;
    auto text = config::readFile(path, &diags);
    if (!text || !config::parseTextProto(*text, path.string(), &scenario, &diags)) {
      std::cerr << diags.str();
      return 2;
    }
    scenario_ref = std::filesystem::absolute(path).string();
  } else {
    scenario = sim::standardScenario();
  }
  std::string error;
  auto world = sim::World::create(scenario, &error);
  if (!world) {
    std::cerr << "panoptes_site: scenario: " << error << "\n";
    return 2;
  }
  Nanos start = 0;
  if (flags.isSet("start-ns")) {
    auto v = flags.getInt("start-ns", std::cerr);
    if (!v) return 2;
    start = *v;
  } else {
    auto in = flags.getDouble("start-in", std::cerr);
    if (!in) return 2;
    start = wallNs() + fromSeconds(*in);
  }
  config::Site site = world->site();
  for (auto& cam : *site.mutable_cameras()) {
    auto* syn = cam.mutable_synthetic();
    syn->set_scenario(scenario_ref);
    syn->set_scenario_camera(cam.id());
    syn->set_start_time_ns(start);
    syn->set_loop(flags.isSet("loop"));
  }
  if (flags.isSet("snapshots"))
    for (auto& r : *site.mutable_rules())
      if (r.kind() != config::RULE_CAMERA_HEALTH) r.set_snapshot(true);
  // Ids name the sinks in the status and the jsonl sink's outbox folder.
  if (!flags.isSet("no-log-sink")) {
    auto* log = site.add_sinks();
    log->set_id("log");
    log->mutable_log();
  }
  if (flags.isSet("sink-jsonl")) {
    auto* jsonl = site.add_sinks();
    jsonl->set_id("jsonl");
    jsonl->mutable_jsonl()->set_path(flags.get("sink-jsonl"));
  }
  site.set_data_dir(flags.get("data-dir"));
  std::string text;
  google::protobuf::TextFormat::PrintToString(site, &text);
  std::ofstream out(flags.get("out"));
  out << "# Site of scenario '" << scenario.name() << "' rendered live, written by panoptes_site.\n"
      << "# Scenario frame 0 is captured at " << formatIso(start) << ".\n"
      << text;
  if (!out) {
    std::cerr << "panoptes_site: cannot write '" << flags.get("out") << "'\n";
    return 2;
  }
  // The file must load as a site (the nodes read it): check it here.
  config::LoadResult check = config::loadSite(flags.get("out"));
  if (!check.ok()) {
    std::cerr << "panoptes_site: the written site does not check:\n" << check.errors.str();
    return 1;
  }
  std::cout << flags.get("out") << ": " << site.cameras_size() << " camera(s), start " << formatIso(start) << "\n";
  return 0;
}
