// panoptes_dataset: writes a synthetic dataset from a scenario.
//
//   panoptes_dataset --scenario FILE | --standard  --out DIR
//                    [--format avi|mp4] [--seconds S]
//
// DIR/site.pbtxt         the Site, exact calibration, file sources
// DIR/<cam>/video.avi    MJPG (or video.mp4, mp4v)
// DIR/<cam>/gt/gt.txt    MOTChallenge: frame(1-based),id,x,y,w,h,conf,class,visibility
// DIR/<cam>/seqinfo.ini
// DIR/world.csv          frame,time_s,walker_id,x,y,z,vx,vy,present
// DIR/events.jsonl       one expected event per line
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/text_format.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "panoptes/common/config.hpp"
#include "panoptes/sim/dataset.hpp"
#include "panoptes/sim/world.hpp"

namespace fs = std::filesystem;

namespace {

constexpr int kUsageError = 2;

void usage(std::ostream& o) {
  o << "usage: panoptes_dataset (--scenario FILE | --standard) --out DIR [--format avi|mp4] [--seconds S]\n"
       "  Renders every camera of the scenario and writes videos, the site config with the\n"
       "  exact calibration, MOTChallenge ground truth, world.csv and events.jsonl into DIR.\n";
}

struct Args {
  std::string scenario;
  bool standard = false;
  std::string out;
  std::string format = "avi";
  std::optional<double> seconds;
};

std::optional<Args> parse(int argc, char** argv, std::string* error) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&](std::string* v) {
      if (i + 1 >= argc) {
        *error = k + " needs a value";
        return false;
      }
      *v = argv[++i];
      return true;
    };
    std::string v;
    if (k == "--scenario") {
      if (!value(&a.scenario)) return std::nullopt;
    } else if (k == "--standard") {
      a.standard = true;
    } else if (k == "--out") {
      if (!value(&a.out)) return std::nullopt;
    } else if (k == "--format") {
      if (!value(&a.format)) return std::nullopt;
      if (a.format != "avi" && a.format != "mp4") {
        *error = "--format must be avi or mp4, not '" + a.format + "'";
        return std::nullopt;
      }
    } else if (k == "--seconds") {
      if (!value(&v)) return std::nullopt;
      char* end = nullptr;
      const double s = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(s > 0)) {
        *error = "--seconds must be a positive number, not '" + v + "'";
        return std::nullopt;
      }
      a.seconds = s;
    } else if (k == "--help" || k == "-h") {
      usage(std::cout);
      std::exit(0);
    } else {
      *error = "unknown argument '" + k + "'";
      return std::nullopt;
    }
  }
  if (a.standard == !a.scenario.empty()) {
    *error = "give exactly one of --scenario FILE or --standard";
    return std::nullopt;
  }
  if (a.out.empty()) {
    *error = "--out DIR is required";
    return std::nullopt;
  }
  return a;
}

void progress(int done, int total, std::chrono::steady_clock::time_point start) {
  const int width = 40;
  const double f = total > 0 ? static_cast<double>(done) / total : 1.0;
  const int fill = static_cast<int>(f * width);
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr, "\r[%s%s] %3d%% %d/%d frames %.1fs", std::string(static_cast<std::size_t>(fill), '#').c_str(),
               std::string(static_cast<std::size_t>(width - fill), '.').c_str(), static_cast<int>(f * 100), done,
               total, el);
  if (done == total) std::fputc('\n', stderr);
  std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  std::string error;
  const auto args = parse(argc, argv, &error);
  if (!args) {
    std::cerr << "panoptes_dataset: " << error << "\n";
    usage(std::cerr);
    return kUsageError;
  }

  panoptes::config::Scenario scenario;
  if (args->standard) {
    scenario = panoptes::sim::standardScenario();
  } else {
    panoptes::config::Diagnostics diags;
    const auto text = panoptes::config::readFile(args->scenario, &diags);
    if (!text || !panoptes::config::parseTextProto(*text, args->scenario, &scenario, &diags)) {
      std::cerr << "panoptes_dataset: cannot load scenario:\n" << diags.str();
      return kUsageError;
    }
  }
  if (args->seconds) scenario.set_duration_s(std::min(scenario.duration_s(), *args->seconds));
  auto world = panoptes::sim::World::create(scenario, &error);
  if (!world) {
    std::cerr << "panoptes_dataset: bad scenario: " << error << "\n";
    return kUsageError;
  }

  panoptes::sim::DatasetWriter writer(*world, args->out, args->format);
  if (!writer.open(&error)) {
    std::cerr << "panoptes_dataset: " << error << "\n";
    return kUsageError;
  }
  const auto start = std::chrono::steady_clock::now();
  const int total = world->frameCount();
  const bool tty = isatty(STDERR_FILENO) != 0;
  for (int f = 0; f < total; ++f) {
    if (!writer.writeFrame(f, &error)) {
      std::cerr << "\npanoptes_dataset: " << error << "\n";
      return 1;
    }
    if (tty ? (f % 5 == 4 || f + 1 == total) : ((f + 1) % (total / 10 + 1) == 0 || f + 1 == total))
      progress(f + 1, total, start);
  }
  if (!writer.finish(&error)) {
    std::cerr << "panoptes_dataset: " << error << "\n";
    return 1;
  }
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cerr << "panoptes_dataset: wrote " << total << " frames x " << world->cameras().size() << " cameras, "
            << world->expectedEvents().size() << " expected events to " << args->out << " in " << el << " s\n";
  return 0;
}
