// panoptes_calibrate: writes a camera's `calibration { ... }` config section
// (protobuf text format, panoptes.config.Calibration).
//
//   panoptes_calibrate intrinsics (--images DIR | IMAGE...) --board 9x6 --square 0.025
//                      [--allow-missing] [--yaml FILE] [--out FILE]
//   panoptes_calibrate stereo --first DIR --second DIR --board 9x6 --square 0.025
//                      --first-intrinsics FILE --second-intrinsics FILE [--first-pose FILE] [--out FILE]
//   panoptes_calibrate pnp --points FILE --intrinsics FILE [--out FILE]
//
// Intrinsics/pose FILEs are OpenCV YAML/XML (camera_matrix, ...) or a text
// Calibration section as this command writes. Reports (RMS and per-view
// reprojection errors) go to stderr, the section to stdout or --out.

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include "panoptes/geometry/camera_model.hpp"
#include "panoptes/geometry/chessboard.hpp"

namespace fs = std::filesystem;
using namespace panoptes;
using namespace panoptes::geometry;

namespace {

constexpr const char* kUsage =
    "usage:\n"
    "  panoptes_calibrate intrinsics (--images DIR | IMAGE...) --board 9x6 --square 0.025\n"
    "                     [--allow-missing] [--yaml FILE] [--out FILE]\n"
    "  panoptes_calibrate stereo --first DIR --second DIR --board 9x6 --square 0.025\n"
    "                     --first-intrinsics FILE --second-intrinsics FILE [--first-pose FILE] [--out FILE]\n"
    "  panoptes_calibrate pnp --points FILE --intrinsics FILE [--out FILE]\n";

struct Args {
  std::map<std::string, std::string> options;
  std::vector<std::string> positional;
  bool has(const std::string& k) const { return options.count(k) > 0; }
  std::string get(const std::string& k) const {
    auto it = options.find(k);
    return it == options.end() ? std::string() : it->second;
  }
};

int fail(const std::string& message) {
  std::cerr << "panoptes_calibrate: " << message << "\n";
  return 1;
}

class ErrorText : public google::protobuf::io::ErrorCollector {
 public:
  explicit ErrorText(std::string file) : file_(std::move(file)) {}
  void AddError(int line, int column, const std::string& message) override {
    text += file_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " + message + "\n";
  }
  std::string text;

 private:
  std::string file_;
};

Expected<config::Calibration> readCalibration(const fs::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".yml" || ext == ".yaml" || ext == ".xml") {
    auto in = readOpenCvIntrinsics(file);
    if (!in) return Error{in.error().str()};
    config::Calibration c;
    *c.mutable_intrinsics() = *in;
    return c;
  }
  std::ifstream stream(file);
  if (!stream) return Error{file.string() + ": cannot open"};
  std::stringstream text;
  text << stream.rdbuf();
  config::Calibration c;
  google::protobuf::TextFormat::Parser parser;
  ErrorText errors(file.string());
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text.str(), &c)) return Error{errors.text};
  if (!c.has_intrinsics()) return Error{file.string() + ": no intrinsics section"};
  return c;
}

Expected<Chessboard> boardFrom(const Args& a) {
  if (!a.has("board") || !a.has("square")) return Error{"--board and --square are required"};
  char* end = nullptr;
  const std::string square = a.get("square");
  const double s = std::strtod(square.c_str(), &end);
  if (end == square.c_str() || *end != '\0') return Error{"--square: not a number: " + square};
  return parseChessboard(a.get("board"), s);
}

Expected<std::vector<fs::path>> imagesFrom(const std::string& dir_or_empty, const std::vector<std::string>& files) {
  if (!dir_or_empty.empty()) return listImages(dir_or_empty);
  if (files.empty()) return Error{"no images given"};
  return std::vector<fs::path>(files.begin(), files.end());
}

int write(const Args& a, const config::Calibration& c, const std::string& comment) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(c, &text);
  std::ostringstream out;
  out << "# panoptes_calibrate: " << comment << "\n"
      << "# paste into the camera's entry: cameras { id: \"...\" calibration { ... } }\n"
      << text;
  if (!a.has("out")) {
    std::cout << out.str();
    return 0;
  }
  std::ofstream file(a.get("out"));
  if (!(file << out.str())) return fail(a.get("out") + ": cannot write");
  std::cerr << "wrote " << a.get("out") << "\n";
  return 0;
}

int intrinsics(const Args& a) {
  auto board = boardFrom(a);
  if (!board) return fail(board.error().str());
  auto images = imagesFrom(a.get("images"), a.positional);
  if (!images) return fail(images.error().str());
  auto result = calibrateIntrinsics(*images, *board, a.has("allow-missing"));
  if (!result) return fail(result.error().str());
  for (const auto& skipped : result->skipped) std::cerr << "skipped (no chessboard): " << skipped << "\n";
  std::cerr << "views: " << result->views.size() << "\n";
  for (const auto& v : result->views) std::cerr << "  " << v.image << ": " << v.rms_px << " px\n";
  std::cerr << "RMS reprojection error: " << result->rms_px << " px\n";
  const config::Intrinsics in = result->intrinsics();
  if (a.has("yaml")) {
    auto written = writeOpenCvIntrinsics(a.get("yaml"), in);
    if (!written) return fail(written.error().str());
  }
  std::ostringstream comment;
  comment << "intrinsics from " << result->views.size() << " chessboard views, RMS " << result->rms_px << " px";
  return write(a, calibrationSection(in), comment.str());
}

int stereo(const Args& a) {
  auto board = boardFrom(a);
  if (!board) return fail(board.error().str());
  if (!a.has("first") || !a.has("second") || !a.has("first-intrinsics") || !a.has("second-intrinsics"))
    return fail("stereo needs --first, --second, --first-intrinsics and --second-intrinsics");
  auto first = listImages(a.get("first"));
  if (!first) return fail(first.error().str());
  auto second = listImages(a.get("second"));
  if (!second) return fail(second.error().str());
  auto c1 = readCalibration(a.get("first-intrinsics"));
  if (!c1) return fail(c1.error().str());
  auto c2 = readCalibration(a.get("second-intrinsics"));
  if (!c2) return fail(c2.error().str());
  auto pose = calibrateStereo(*first, *second, *board, c1->intrinsics(), c2->intrinsics());
  if (!pose) return fail(pose.error().str());
  for (const auto& v : pose->views) std::cerr << "  " << v.image << ": " << v.rms_px << " px\n";
  std::cerr << "RMS reprojection error: " << pose->rms_px << " px\n";
  // X2 = R X1 + t; with the first camera's world pose X1 = R1 Xw + t1 the
  // second is at R R1, R t1 + t. Without it the first camera is the world.
  cv::Matx33d R = pose->R;
  cv::Vec3d t = pose->t;
  std::string frame = "first camera's frame";
  if (a.has("first-pose")) {
    auto p = readCalibration(a.get("first-pose"));
    if (!p) return fail(p.error().str());
    if (!p->has_extrinsics()) return fail(a.get("first-pose") + ": no extrinsics");
    auto R1 = rotationFromExtrinsics(p->extrinsics());
    if (!R1) return fail(a.get("first-pose") + ": " + R1.error().str());
    if (p->extrinsics().tvec_size() != 3) return fail(a.get("first-pose") + ": extrinsics.tvec needs 3 values");
    const cv::Vec3d t1(p->extrinsics().tvec(0), p->extrinsics().tvec(1), p->extrinsics().tvec(2));
    t = R * t1 + t;
    R = R * *R1;
    frame = "world frame";
  }
  std::ostringstream comment;
  comment << "second camera, pose in the " << frame << " from " << pose->views.size() << " pairs, RMS "
          << pose->rms_px << " px";
  return write(a, calibrationSection(c2->intrinsics(), &R, &t), comment.str());
}

int pnp(const Args& a) {
  if (!a.has("points") || !a.has("intrinsics")) return fail("pnp needs --points and --intrinsics");
  auto points = readWorldPoints(a.get("points"));
  if (!points) return fail(points.error().str());
  auto c = readCalibration(a.get("intrinsics"));
  if (!c) return fail(c.error().str());
  auto pose = solveWorldPose(*points, c->intrinsics());
  if (!pose) return fail(a.get("points") + ": " + pose.error().str());
  for (std::size_t i = 0; i < pose->errors_px.size(); ++i)
    std::cerr << "  point " << i + 1 << ": " << pose->errors_px[i] << " px\n";
  std::cerr << "RMS reprojection error: " << pose->rms_px << " px\n";
  std::ostringstream comment;
  comment << "world pose from " << points->size() << " points, RMS " << pose->rms_px << " px";
  return write(a, calibrationSection(c->intrinsics(), &pose->R, &pose->t), comment.str());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << kUsage;
    return 2;
  }
  const std::string command = argv[1];
  Args a;
  for (int i = 2; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--allow-missing") {
      a.options["allow-missing"] = "1";
    } else if (arg.rfind("--", 0) == 0) {
      if (i + 1 >= argc) return fail(arg + " needs a value\n" + kUsage);
      a.options[arg.substr(2)] = argv[++i];
    } else {
      a.positional.push_back(arg);
    }
  }
  if (command == "intrinsics") return intrinsics(a);
  if (command == "stereo") return stereo(a);
  if (command == "pnp") return pnp(a);
  std::cerr << kUsage;
  return 2;
}
