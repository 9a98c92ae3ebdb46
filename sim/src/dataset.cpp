// DatasetWriter: videos, calibration and ground truth of a World on disk.
#include "panoptes/sim/dataset.hpp"

#include <cstdio>
#include <system_error>
#include <thread>

#include <google/protobuf/text_format.h>
#include <opencv2/videoio.hpp>

namespace panoptes::sim {

namespace fs = std::filesystem;

namespace {

std::string jsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// Fixed-point with 4 decimals, or shortest ("%g") when `shortest`.
std::string fmt(double v, bool shortest = false) {
  char buf[64];
  if (shortest)
    std::snprintf(buf, sizeof buf, "%g", v);
  else
    std::snprintf(buf, sizeof buf, "%.4f", v);
  return buf;
}

bool writeText(const fs::path& p, const std::string& text, std::string* error) {
  std::ofstream o(p, std::ios::binary | std::ios::trunc);
  o << text;
  o.close();
  if (!o) {
    *error = "cannot write " + p.string();
    return false;
  }
  return true;
}

}  // namespace

std::string toJson(const ExpectedEvent& e) {
  std::string s = "{\"time_s\":" + fmt(e.time_s) + ",\"kind\":" + jsonString(e.kind) +
                  ",\"walker_id\":" + std::to_string(e.walker_id) + ",\"where\":" + jsonString(e.where) +
                  ",\"direction\":" + jsonString(e.direction) + ",\"rule_id\":" + jsonString(e.rule_id) +
                  ",\"position\":{\"x\":" + fmt(e.position.x) + ",\"y\":" + fmt(e.position.y) +
                  ",\"z\":" + fmt(e.position.z) + "}}";
  return s;
}

DatasetWriter::DatasetWriter(const World& world, fs::path dir, std::string format)
    : world_(world), dir_(std::move(dir)), format_(std::move(format)) {}

DatasetWriter::~DatasetWriter() = default;

bool DatasetWriter::open(std::string* error) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec || !fs::is_directory(dir_)) {
    *error = "cannot create output folder " + dir_.string() + (ec ? ": " + ec.message() : "");
    return false;
  }
  world_csv_.open(dir_ / "world.csv", std::ios::trunc);
  if (!world_csv_) {
    *error = "cannot write " + (dir_ / "world.csv").string() + " (is the folder writable?)";
    return false;
  }
  world_csv_ << "frame,time_s,walker_id,x,y,z,vx,vy,present\n";
  const bool mp4 = format_ == "mp4";
  frames_.resize(world_.cameras().size());
  boxes_.resize(world_.cameras().size());
  const int fourcc = mp4 ? cv::VideoWriter::fourcc('m', 'p', '4', 'v') : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  for (const auto& cam : world_.cameras()) {
    const fs::path cdir = dir_ / cam.id();
    fs::create_directories(cdir / "gt", ec);
    if (ec) {
      *error = "cannot create " + (cdir / "gt").string() + ": " + ec.message();
      return false;
    }
    const fs::path video = cdir / (mp4 ? "video.mp4" : "video.avi");
    auto w = std::make_unique<cv::VideoWriter>();
    if (!w->open(video.string(), cv::CAP_ANY, fourcc, world_.fps(), cam.imageSize(), true) ||
        !w->isOpened()) {
      *error = "cannot open video writer for " + video.string();
      return false;
    }
    w->set(cv::VIDEOWRITER_PROP_QUALITY, 90);  // MJPG quality, 0..100
    videos_.push_back(std::move(w));
    gt_.emplace_back(cdir / "gt" / "gt.txt", std::ios::trunc);
    if (!gt_.back()) {
      *error = "cannot write " + (cdir / "gt" / "gt.txt").string();
      return false;
    }
  }
  return true;
}

bool DatasetWriter::writeFrame(int frame, std::string* error) {
  const double time_s = frame / world_.fps();
  // One thread per camera: rendering and JPEG encoding dominate and the
  // cameras are independent (World is read-only, its scratch is per thread).
  auto one = [this, frame](std::size_t c) {
    world_.render(c, frame, frames_[c], &boxes_[c]);
    videos_[c]->write(frames_[c]);
    char row[128];
    for (const auto& b : boxes_[c]) {
      std::snprintf(row, sizeof row, "%d,%u,%.2f,%.2f,%.2f,%.2f,1,1,%.4f\n", frame + 1, b.walker_id, b.x, b.y, b.w,
                    b.h, b.visibility);
      gt_[c] << row;
    }
  };
  std::vector<std::thread> workers;
  for (std::size_t c = 1; c < world_.cameras().size(); ++c) workers.emplace_back(one, c);
  one(0);
  for (auto& w : workers) w.join();
  char line[160];
  for (const auto& w : world_.walkers(frame)) {
    if (!w.active) continue;
    std::snprintf(line, sizeof line, "%d,%.4f,%u,%.4f,%.4f,%.4f,%.4f,%.4f,%d\n", frame + 1, time_s, w.id,
                  w.position.x, w.position.y, w.position.z, w.velocity.x, w.velocity.y, w.present ? 1 : 0);
    world_csv_ << line;
  }
  if (!world_csv_) {
    *error = "write failed in " + dir_.string();
    return false;
  }
  ++frames_written_;
  return true;
}

bool DatasetWriter::finish(std::string* error) {
  for (auto& v : videos_) v->release();
  for (auto& g : gt_) g.close();
  world_csv_.close();
  const bool mp4 = format_ == "mp4";

  config::Site site = world_.site();
  for (int i = 0; i < site.cameras_size(); ++i) {
    auto* cam = site.mutable_cameras(i);
    auto* file = cam->mutable_file();  // replaces the synthetic source (oneof)
    file->set_path(cam->id() + (mp4 ? "/video.mp4" : "/video.avi"));
    file->set_realtime(true);
  }
  std::string text;
  google::protobuf::TextFormat::PrintToString(site, &text);
  if (!writeText(dir_ / "site.pbtxt",
                 "# Generated by panoptes_dataset from scenario '" + world_.scenario().name() +
                     "' (seed " + std::to_string(world_.scenario().seed()) + "); calibration is exact.\n" + text,
                 error))
    return false;

  for (const auto& cam : world_.cameras()) {
    const std::string ini = "[Sequence]\nname=" + cam.id() + "\nimDir=img1\nframeRate=" + fmt(world_.fps(), true) +
                            "\nseqLength=" + std::to_string(frames_written_) + "\nimWidth=" +
                            std::to_string(cam.imageSize().width) + "\nimHeight=" + std::to_string(cam.imageSize().height) +
                            "\nimExt=.jpg\n";
    if (!writeText(dir_ / cam.id() / "seqinfo.ini", ini, error)) return false;
  }
  std::string events;
  for (const auto& e : world_.expectedEvents()) events += toJson(e) + "\n";
  if (!writeText(dir_ / "events.jsonl", events, error)) return false;
  return true;
}

}  // namespace panoptes::sim
