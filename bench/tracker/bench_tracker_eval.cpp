// bench_tracker_eval: the tracker over a scenario's cameras, rendered live
// by panoptes_sim (no files), scored against the simulator's ground truth as
// MOTChallenge would (panoptes/eval/mot.hpp).
// Per scenario, one table row per matching method and for the colour mode:
// MOTA, IDF1 and ID switches per camera and their mean with HOTA, and frames
// per second of the tracker alone (rendering excluded), one core; then one
// line per scenario for the default settings.
//
//   bench_tracker_eval [--scenario standard|FILE]... [--seconds S | --frames N] [--check]
//                      [--min-mota M] [--min-idf1 I] [--min-camera-mota C] [--only METHOD|default]
//                      [--config 'text-format TrackerConfig fields'] [--coast-report S]
//                      [--dump DIR] [--detections] [--encodings raw,jpeg85,...] [--max-mota-loss L]
//                      [--loss-over-scenarios]
// --detections also scores the foreground detector alone (each blob a
// result): precision, recall and MOTP bound what tracking can reach.
// --dump writes DIR/<camera>.gt.txt and DIR/<camera>.<method>.txt, the
// MOTChallenge files it scored (panoptes_moteval reads them).
// --check exits 1 unless the default settings reach, on every scenario,
// mean MOTA >= --min-mota (default 0.80), mean IDF1 >= --min-idf1 (0.75)
// and MOTA >= --min-camera-mota (0) on each camera; `--only default --check`
// is what ctest runs (TrackerBench.*).
// --encodings: the frames as the tracker would get them over the bus: raw
// (the rendered BGR), or jpegQ (JPEG of quality Q, through the camera's
// encodeFrame and the tracker's decodeFrame). Per encoding: bytes per
// second per camera on the bus and the tracking figures, beside raw's of
// the same run; --max-mota-loss L (with --check) exits 1 unless every
// encoding's mean MOTA is within L of raw's on every scenario, or, with
// --loss-over-scenarios, its MOTA averaged over the scenarios within L of
// raw's so averaged (one scenario's MOTA moves by +-0.03 with any small
// change of the input, JPEG's artefacts included: the mean over several
// sites measures what the encoding costs).

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/text_format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "panoptes/common/frame_codec.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/sim/world.hpp"
#include "panoptes/tracker/detection.hpp"
#include "panoptes/tracker/geometry.hpp"
#include "panoptes/eval/mot.hpp"
#include "panoptes/tracker/tracker.hpp"

namespace {

using panoptes::config::TrackerConfig;
namespace tr = panoptes::tracker;
namespace eval = panoptes::eval;

struct Variant {
  std::string name;
  TrackerConfig config;
  bool is_default = false;
};

std::vector<Variant> variants() {
  std::vector<Variant> v;
  const std::pair<const char*, panoptes::config::MatchMethodConfig> methods[] = {
      {"SQDIFF", panoptes::config::MATCH_SQDIFF},       {"SQDIFF_NORMED", panoptes::config::MATCH_SQDIFF_NORMED},
      {"CCORR", panoptes::config::MATCH_CCORR},         {"CCORR_NORMED", panoptes::config::MATCH_CCORR_NORMED},
      {"CCOEFF", panoptes::config::MATCH_CCOEFF},       {"CCOEFF_NORMED", panoptes::config::MATCH_CCOEFF_NORMED}};
  const TrackerConfig defaults;
  for (const auto& [label, method] : methods) {
    Variant x{label, TrackerConfig(), method == defaults.method()};
    x.config.set_method(method);
    v.push_back(x);
  }
  Variant colour{"COLOR (mode)", TrackerConfig(), false};
  colour.config.set_mode(panoptes::config::MODE_COLOR);
  v.push_back(colour);
  return v;
}

// How frames reach the tracker: raw, or JPEG of a quality.
struct Encoding {
  std::string name;
  int quality = 0;  // 0: raw
};

std::optional<std::vector<Encoding>> parseEncodings(const std::string& list) {
  std::vector<Encoding> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    start = comma + 1;
    if (name == "raw") {
      out.push_back({name, 0});
      continue;
    }
    char* end = nullptr;
    const long q = name.rfind("jpeg", 0) == 0 ? std::strtol(name.c_str() + 4, &end, 10) : 0;
    if (!end || *end != '\0' || q < 1 || q > 100) {
      std::fprintf(stderr, "--encodings: '%s' is neither raw nor jpegQ with Q in 1..100\n", name.c_str());
      return std::nullopt;
    }
    out.push_back({name, static_cast<int>(q)});
  }
  return out;
}

int usage() {
  std::fprintf(stderr,
               "usage: bench_tracker_eval [--scenario standard|FILE]... [--seconds S | --frames N] [--check]\n"
               "                          [--min-mota M] [--min-idf1 I] [--min-camera-mota C] [--only NAME]\n"
               "                          [--config TEXT] [--coast-report S] [--dump DIR] [--detections]\n"
               "                          [--encodings raw,jpeg85,...] [--max-mota-loss L] [--loss-over-scenarios]\n");
  return 2;
}

struct Options {
  double seconds = 0;
  int frames = 0;
  bool check = false;
  double min_mota = 0.80, min_idf1 = 0.75, min_camera_mota = 0;
  std::string only;
  std::string overrides;  // text-format TrackerConfig fields applied to every variant
  std::string dump;
  bool detections_too = false;
  double coast_report_s = 0;  // measured: reporting coasting boxes costs more FP than it gains
  std::vector<std::string> scenarios;
  std::vector<Encoding> encodings{{"raw", 0}};
  double max_mota_loss = -1;  // < 0: not checked
  bool loss_over_scenarios = false;
};

// The default settings' figures on one scenario.
struct Summary {
  std::string scenario;
  std::string encoding;
  double bytes_per_s = 0;  // per camera, mean
  std::size_t cameras = 0;
  double mota = 0, idf1 = 0, hota = 0, min_camera_mota = 0;
  long idsw = 0;
  std::string worst_camera;
  bool met = false;
};

// One scenario: every variant on every camera, for each encoding (a
// Summary each); nullopt when it cannot run.
std::optional<std::vector<Summary>> runScenario(const panoptes::config::Scenario& scenario, const Options& o) {
  std::string error;
  auto world = panoptes::sim::World::create(scenario, &error);
  if (!world) {
    std::fprintf(stderr, "scenario '%s': %s\n", scenario.name().c_str(), error.c_str());
    return std::nullopt;
  }
  const double seconds = o.seconds;
  const int frames_flag = o.frames;
  const bool detections_too = o.detections_too;
  const double coast_report_s = o.coast_report_s;
  const std::string& dump = o.dump;
  int frames = world->frameCount();
  if (seconds > 0) frames = std::min(frames, static_cast<int>(seconds * world->fps()));
  if (frames_flag > 0) frames = std::min(frames, frames_flag);
  const auto& cameras = world->cameras();
  auto all = variants();
  for (auto& v : all) {
    if (!google::protobuf::TextFormat::MergeFromString(o.overrides, &v.config)) {
      std::fprintf(stderr, "--config: cannot parse '%s'\n", o.overrides.c_str());
      return std::nullopt;
    }
  }
  if (!o.only.empty()) {
    std::erase_if(all, [&](const Variant& v) { return o.only == "default" ? !v.is_default : v.name.rfind(o.only, 0) != 0; });
    if (all.empty()) {
      std::fprintf(stderr, "--only %s: no such method\n", o.only.c_str());
      return std::nullopt;
    }
  }
  std::printf("bench_tracker_eval: scenario '%s', %zu cameras, %d frames each (%.1f s at %.0f fps), one core\n",
              scenario.name().c_str(), cameras.size(), frames, frames / world->fps(), world->fps());

  struct Cell {
    eval::MotMetrics m;
    double fps = 0;
  };
  // Rows: each variant under each encoding (encoding-major).
  const std::size_t n_enc = o.encodings.size(), rows = n_enc * all.size();
  auto rowName = [&](std::size_t r) {
    const std::string& v = all[r % all.size()].name;
    return n_enc > 1 ? v + " " + o.encodings[r / all.size()].name : v;
  };
  std::vector<std::vector<Cell>> cells(rows, std::vector<Cell>(cameras.size()));
  // Per encoding and camera: bytes on the bus per frame, codec time.
  std::vector<std::vector<double>> bytes(n_enc, std::vector<double>(cameras.size(), 0.0));
  std::vector<double> codec_s(n_enc, 0.0);
  long coded = 0;
  cv::Mat bgr;
  std::vector<panoptes::msg::Frame> messages(n_enc);
  std::vector<cv::Mat> images(n_enc);
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    std::vector<tr::Tracker> trackers;
    for (std::size_t r = 0; r < rows; ++r) {
      const Variant& v = all[r % all.size()];
      const tr::PersonSize person = tr::personSizeFrom(cameras[c], v.config.person_height_m(), v.config.person_width_m());
      auto created = tr::Tracker::create(v.config, {}, person);
      if (!created.ok()) {
        std::fprintf(stderr, "%s: %s\n", v.name.c_str(), created.error().str().c_str());
        return std::nullopt;
      }
      trackers.push_back(std::move(created.value()));
    }
    std::vector<eval::MotEntry> gt;
    std::vector<std::vector<eval::MotEntry>> results(rows);
    std::optional<tr::ForegroundDetector> detector;
    if (detections_too) {
      detector.emplace(all.front().config, tr::personSizeFrom(cameras[c], all.front().config.person_height_m(), all.front().config.person_width_m()));
    }
    std::vector<eval::MotEntry> blobs;
    std::vector<double> busy_s(rows, 0.0);
    int processed = 0;
    for (int f = 0; f < frames; ++f) {
      if (world->inOutage(c, f)) continue;
      std::vector<panoptes::sim::GroundTruthBox> boxes;
      world->render(c, f, bgr, &boxes);
      const std::int64_t t_ns = panoptes::frameTimeNs(world->startTimeNs(), f, world->fps());
      for (const auto& b : boxes) {
        gt.push_back({f + 1, static_cast<long>(b.walker_id), cv::Rect2d(b.x, b.y, b.w, b.h), 1, 1, b.visibility});
      }
      if (detector) {
        cv::Mat gray;
        cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
        long id = 0;
        for (const auto& b : detector->detect(all.front().config.detect_in_color() ? bgr : gray))
          blobs.push_back({f + 1, ++id + 1000L * f, b.box, 1, 1, 1});
      }
      for (std::size_t e = 0; e < n_enc; ++e) {
        if (o.encodings[e].quality == 0) {
          images[e] = bgr;
          bytes[e][c] += static_cast<double>(bgr.total() * bgr.elemSize());
          continue;
        }
        std::string why;
        const auto start = std::chrono::steady_clock::now();
        if (!panoptes::encodeFrame(bgr, panoptes::msg::JPEG, o.encodings[e].quality, &messages[e], &why) ||
            (images[e] = panoptes::decodeFrame(messages[e], &why)).empty()) {
          std::fprintf(stderr, "%s frame %d of %s: %s\n", o.encodings[e].name.c_str(), f, cameras[c].id().c_str(),
                       why.c_str());
          return std::nullopt;
        }
        codec_s[e] += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        bytes[e][c] += static_cast<double>(messages[e].data().size());
      }
      ++coded;
      for (std::size_t r = 0; r < rows; ++r) {
        const auto start = std::chrono::steady_clock::now();
        const tr::Tracks tracks = trackers[r].update(images[r / all.size()], t_ns);
        busy_s[r] += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        for (const auto& t : tracks) {
          if (tr::inResults(t, coast_report_s)) results[r].push_back({f + 1, static_cast<long>(t.id), t.box, t.score, 1, 1});
        }
      }
      ++processed;
    }
    if (!dump.empty()) {
      std::filesystem::create_directories(dump);
      const std::string prefix = dump + "/" + scenario.name() + "." + cameras[c].id();
      std::ofstream g(prefix + ".gt.txt");
      for (const auto& e : gt)
        g << e.frame << ',' << e.id << ',' << e.box.x << ',' << e.box.y << ',' << e.box.width << ',' << e.box.height
          << ",1,1," << e.visibility << '\n';
      if (detector) {
        std::ofstream r(prefix + ".DETECTIONS.txt");
        for (const auto& e : blobs)
          r << e.frame << ',' << e.id << ',' << e.box.x << ',' << e.box.y << ',' << e.box.width << ',' << e.box.height
            << ",1,-1,-1,-1\n";
      }
      for (std::size_t v = 0; v < rows; ++v) {
        std::string name = all[v % all.size()].name.substr(0, all[v % all.size()].name.find(' '));
        if (n_enc > 1) name += "." + o.encodings[v / all.size()].name;
        std::ofstream r(prefix + "." + name + ".txt");
        for (const auto& e : results[v])
          r << e.frame << ',' << e.id << ',' << e.box.x << ',' << e.box.y << ',' << e.box.width << ',' << e.box.height
            << ',' << e.conf << ",-1,-1,-1\n";
      }
    }
    if (detector) {
      const auto m = eval::evaluateMot(gt, blobs);
      std::printf("  detector alone %s: precision %.3f  recall %.3f  MOTP %.3f  TP %ld  FP %ld  FN %ld\n",
                  cameras[c].id().c_str(), m.precision, m.recall, m.motp, m.tp, m.fp, m.fn);
    }
    for (std::size_t v = 0; v < rows; ++v) {
      cells[v][c].m = eval::evaluateMot(gt, results[v]);
      cells[v][c].fps = busy_s[v] > 0 ? processed / busy_s[v] : 0;
    }
    for (auto& b : bytes) b[c] /= std::max(processed, 1);  // per frame
  }

  int name_width = 15;
  for (std::size_t r = 0; r < rows; ++r) name_width = std::max(name_width, static_cast<int>(rowName(r).size()));
  std::printf("\n%-*s", name_width, "method");
  for (const auto& cam : cameras) std::printf(" | %-6s MOTA  IDF1 IDSW", cam.id().c_str());
  std::printf(" | mean MOTA  IDF1  HOTA IDSW    fps\n");
  std::vector<Summary> summaries(n_enc);
  for (std::size_t e = 0; e < n_enc; ++e) {
    summaries[e].scenario = scenario.name();
    summaries[e].encoding = o.encodings[e].name;
    summaries[e].cameras = cameras.size();
  }
  for (std::size_t v = 0; v < rows; ++v) {
    const bool is_default = all[v % all.size()].is_default;
    Summary& summary = summaries[v / all.size()];
    double mota = 0, idf1 = 0, hota = 0, fps = 0, worst = 1;
    long idsw = 0;
    std::string worst_camera;
    std::printf("%-*s", name_width, rowName(v).c_str());
    for (std::size_t c = 0; c < cameras.size(); ++c) {
      const auto& cell = cells[v][c];
      std::printf(" |      %5.3f %5.3f %4ld", cell.m.mota, cell.m.idf1, cell.m.id_switches);
      mota += cell.m.mota;
      idf1 += cell.m.idf1;
      hota += cell.m.hota;
      idsw += cell.m.id_switches;
      fps += cell.fps;
      if (cell.m.mota < worst) worst = cell.m.mota, worst_camera = cameras[c].id();
    }
    const double n = static_cast<double>(cameras.size());
    std::printf(" |     %5.3f %5.3f %5.3f %4ld %6.0f%s\n", mota / n, idf1 / n, hota / n, idsw, fps / n,
                is_default ? "  (default)" : "");
    if (is_default) {
      summary.mota = mota / n;
      summary.idf1 = idf1 / n;
      summary.hota = hota / n;
      summary.idsw = idsw;
      summary.min_camera_mota = worst;
      summary.worst_camera = worst_camera;
      summary.met = summary.mota >= o.min_mota && summary.idf1 >= o.min_idf1 && worst >= o.min_camera_mota;
    }
  }
  for (std::size_t v = 0; v < rows; ++v) {
    if (!all[v % all.size()].is_default) continue;
    for (std::size_t c = 0; c < cameras.size(); ++c) {
      std::printf("  %s %s: %s\n", rowName(v).c_str(), cameras[c].id().c_str(), eval::summary(cells[v][c].m).c_str());
    }
  }
  if (n_enc > 1 || o.encodings.front().quality > 0) {
    // The bus's side: bytes per second per camera at the scenario's rate,
    // and the default settings' figures, against the first encoding.
    std::size_t def = 0;
    while (def < all.size() && !all[def].is_default) ++def;
    std::printf("\nencodings (default settings; bytes/s per camera at %.0f fps; d: against %s, same run):\n%-8s",
                world->fps(), o.encodings.front().name.c_str(), "encoding");
    for (const auto& cam : cameras) std::printf(" | %-6s   MB/s  MOTA  IDF1", cam.id().c_str());
    std::printf(" | mean   MB/s  MOTA  IDF1  dMOTA  dIDF1 | codec ms/frame\n");
    for (std::size_t e = 0; e < n_enc; ++e) {
      std::printf("%-8s", o.encodings[e].name.c_str());
      double mean_bytes = 0;
      for (std::size_t c = 0; c < cameras.size(); ++c) {
        const auto& m = def < all.size() ? cells[e * all.size() + def][c].m : eval::MotMetrics{};
        std::printf(" |        %6.2f %5.3f %5.3f", bytes[e][c] * world->fps() / 1e6, m.mota, m.idf1);
        mean_bytes += bytes[e][c] / static_cast<double>(cameras.size());
      }
      summaries[e].bytes_per_s = mean_bytes * world->fps();
      std::printf(" |      %6.2f %5.3f %5.3f %+6.3f %+6.3f | %6.2f\n", summaries[e].bytes_per_s / 1e6,
                  summaries[e].mota, summaries[e].idf1, summaries[e].mota - summaries.front().mota,
                  summaries[e].idf1 - summaries.front().idf1, coded > 0 ? 1e3 * codec_s[e] / static_cast<double>(coded) : 0);
    }
  }
  std::printf("\n");
  return summaries;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    auto number = [&](double* out) {
      if (i + 1 >= argc) return false;
      char* end = nullptr;
      *out = std::strtod(argv[++i], &end);
      return end != argv[i] && *end == '\0';
    };
    double x = 0;
    if (a == "--check") {
      o.check = true;
    } else if (a == "--seconds" && number(&o.seconds)) {
    } else if (a == "--frames" && number(&x)) {
      o.frames = static_cast<int>(x);
    } else if (a == "--min-mota" && number(&o.min_mota)) {
    } else if (a == "--min-idf1" && number(&o.min_idf1)) {
    } else if (a == "--min-camera-mota" && number(&o.min_camera_mota)) {
    } else if (a == "--only" && i + 1 < argc) {
      o.only = argv[++i];
    } else if (a == "--config" && i + 1 < argc) {
      o.overrides = argv[++i];
    } else if (a == "--detections") {
      o.detections_too = true;
    } else if (a == "--dump" && i + 1 < argc) {
      o.dump = argv[++i];
    } else if (a == "--coast-report" && number(&o.coast_report_s)) {
    } else if (a == "--scenario" && i + 1 < argc) {
      o.scenarios.push_back(argv[++i]);
    } else if (a == "--encodings" && i + 1 < argc) {
      auto e = parseEncodings(argv[++i]);
      if (!e) return 2;
      o.encodings = std::move(*e);
    } else if (a == "--max-mota-loss" && number(&o.max_mota_loss)) {
    } else if (a == "--loss-over-scenarios") {
      o.loss_over_scenarios = true;
    } else {
      return usage();
    }
  }
  if (o.scenarios.empty()) o.scenarios.push_back("standard");
  cv::setNumThreads(1);
  std::vector<Summary> all;
  for (const auto& name : o.scenarios) {
    std::string error;
    const auto scenario = panoptes::sim::scenarioFrom(name, &error);
    if (!scenario) {
      std::fprintf(stderr, "%s", error.c_str());
      return 2;
    }
    auto s = runScenario(*scenario, o);
    if (!s) return 2;
    all.insert(all.end(), s->begin(), s->end());
  }
  const bool several = o.encodings.size() > 1;
  std::printf("default settings: scenario  cameras  mean MOTA  IDF1   HOTA  IDSW  worst camera MOTA\n");
  bool ok = true;
  const Summary* raw = nullptr;  // the scenario's raw figures, for the loss
  for (const auto& s : all) {
    if (s.encoding == "raw") raw = &s;
    else if (raw && raw->scenario != s.scenario) raw = nullptr;
    const std::string name = several ? s.scenario + " " + s.encoding : s.scenario;
    bool met = s.met;
    std::string loss;
    if (o.max_mota_loss >= 0 && raw && &s != raw) {
      const bool kept = s.mota >= raw->mota - o.max_mota_loss;
      if (!o.loss_over_scenarios) met = met && kept;
      char buf[96];
      std::snprintf(buf, sizeof buf, "  MOTA %+.3f against raw%s", s.mota - raw->mota,
                    kept ? "" : (o.loss_over_scenarios ? " (beyond the bound on this site alone)" : " (loses too much)"));
      loss = buf;
    }
    std::printf("  %-24s %7zu  %9.3f  %5.3f  %5.3f  %4ld  %s %.3f  %s%s\n", name.c_str(), s.cameras, s.mota, s.idf1,
                s.hota, s.idsw, s.worst_camera.c_str(), s.min_camera_mota, met ? "met" : "NOT met", loss.c_str());
    ok = ok && met;
  }
  if (o.max_mota_loss >= 0 && o.loss_over_scenarios) {
    // Each encoding's MOTA averaged over the scenarios, against raw's.
    std::map<std::string, std::pair<double, int>> mean;
    for (const auto& s : all) {
      auto& m = mean[s.encoding];
      m.first += s.mota;
      ++m.second;
    }
    const auto r = mean.find("raw");
    for (const auto& [encoding, m] : mean) {
      if (r == mean.end() || encoding == "raw") continue;
      const double d = m.first / m.second - r->second.first / r->second.second;
      const bool kept = d >= -o.max_mota_loss;
      std::printf("  %-24s MOTA %+.3f against raw over %d scenarios%s\n", encoding.c_str(), d, m.second,
                  kept ? "" : " (loses too much)");
      ok = ok && kept;
    }
  }
  std::printf("targets: mean MOTA >= %.2f, mean IDF1 >= %.2f, every camera MOTA >= %.2f", o.min_mota, o.min_idf1,
              o.min_camera_mota);
  if (o.max_mota_loss >= 0) {
    std::printf(", mean MOTA within %.3f of raw's%s", o.max_mota_loss, o.loss_over_scenarios ? " over the scenarios" : "");
  }
  std::printf("\n");
  if (o.check && !ok) {
    std::printf("FAILED: the default settings miss the targets\n");
    return 1;
  }
  return 0;
}
