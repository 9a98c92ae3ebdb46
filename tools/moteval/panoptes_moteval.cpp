// panoptes_moteval: scores a MOTChallenge result file against gt.txt.
//   panoptes_moteval --gt gt.txt --result result.txt [--iou 0.5] [--min-visibility 0.25]
// Prints MOTA, MOTP, IDF1, ID switches, precision, recall, FP, FN (see
// panoptes/eval/mot.hpp for the matching rules). Exit code 0 on
// success, 2 on bad arguments or unreadable files.

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <string_view>

#include "panoptes/eval/mot.hpp"

namespace {

int usage(const char* why) {
  std::fprintf(stderr,
               "%s\nusage: panoptes_moteval --gt GT.txt --result RESULT.txt [--iou 0.5] "
               "[--min-visibility 0.25]\n",
               why);
  return 2;
}

bool number(const char* text, double& out) {
  char* end = nullptr;
  out = std::strtod(text, &end);
  return end != text && *end == '\0';
}

}  // namespace

int main(int argc, char** argv) {
  std::string gt_path, result_path;
  panoptes::eval::MotOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      usage("Scores a MOTChallenge result file against gt.txt.");
      return 0;
    }
    if (i + 1 >= argc) return usage(("missing value after " + std::string(arg)).c_str());
    const char* value = argv[++i];
    if (arg == "--gt") {
      gt_path = value;
    } else if (arg == "--result") {
      result_path = value;
    } else if (arg == "--iou") {
      if (!number(value, options.iou_threshold) || options.iou_threshold <= 0 || options.iou_threshold > 1)
        return usage("--iou must be in (0, 1]");
    } else if (arg == "--min-visibility") {
      if (!number(value, options.min_visibility)) return usage("--min-visibility must be a number");
    } else {
      return usage(("unknown flag " + std::string(arg)).c_str());
    }
  }
  if (gt_path.empty() || result_path.empty()) return usage("--gt and --result are required");
  auto read = [](const std::string& path, bool gt) -> panoptes::Expected<std::vector<panoptes::eval::MotEntry>> {
    std::ifstream in(path);
    if (!in) return panoptes::Error{path, "cannot open"};
    auto entries = panoptes::eval::readMot(in, gt);
    if (!entries.ok()) return panoptes::Error{path + ": " + entries.error().field, entries.error().message};
    return entries;
  };
  auto gt = read(gt_path, true);
  if (!gt.ok()) return usage(gt.error().str().c_str());
  auto result = read(result_path, false);
  if (!result.ok()) return usage(result.error().str().c_str());
  const auto m = panoptes::eval::evaluateMot(*gt, *result, options);
  std::printf("MOTA       %.4f\nMOTP       %.4f\nIDF1       %.4f\nHOTA       %.4f\nDetA       %.4f\nAssA       %.4f\n"
              "LocA       %.4f\nIDP        %.4f\nIDR        %.4f\n"
              "precision  %.4f\nrecall     %.4f\nTP         %ld\nFP         %ld\nFN         %ld\n"
              "IDSW       %ld\nFrag       %ld\nGT boxes   %ld\nGT ids     %d\nMT         %d\nML         %d\n",
              m.mota, m.motp, m.idf1, m.hota, m.deta, m.assa, m.loca, m.idp, m.idr, m.precision, m.recall, m.tp,
              m.fp, m.fn, m.id_switches, m.fragmentations, m.gt, m.gt_ids, m.mostly_tracked, m.mostly_lost);
  return 0;
}
