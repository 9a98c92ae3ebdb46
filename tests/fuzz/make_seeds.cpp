// Writes the seed corpus of every harness (tests/fuzz/corpus/<harness>/),
// from messages built here the way the nodes build them and from the
// project's own site files: every seed has an origin in this file.
//   make_seeds <corpus dir> <source root>
// tests/fuzz/run.sh runs it and fails when the committed corpus differs
// (so a change of a schema or of the codec that changes a seed shows up).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/text_format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "envelope_codec.hpp"
#include "messages.hpp"
#include "panoptes/appearance/bins.hpp"
#include "panoptes/bus/typed.hpp"
#include "panoptes/common/config.hpp"
#include "panoptes/common/frame_codec.hpp"

namespace fs = std::filesystem;
using namespace panoptes;

namespace {

void write(const fs::path& file, std::string_view bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string bytesOf(const std::vector<std::uint8_t>& v) { return {v.begin(), v.end()}; }

// Serialized with map entries in key order, so the seeds are the same every run.
std::string bytesOf(const google::protobuf::MessageLite& m) {
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    if (!m.SerializeToCodedStream(&coded)) throw std::runtime_error("cannot serialize " + m.GetTypeName());
  }
  return out;
}

// A small scene: a grey ramp with a dark person-sized block.
cv::Mat image(int w, int h) {
  cv::Mat img(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(x * 8), static_cast<std::uint8_t>(y * 8), 128);
  cv::rectangle(img, {w / 3, h / 4, w / 4, h / 2}, cv::Scalar(20, 30, 40), cv::FILLED);
  return img;
}

msg::Frame frame(msg::Encoding e, int w, int h) {
  msg::Frame f;
  f.set_camera_id("cam1");
  f.set_seq(7);
  f.set_capture_time_ns(1'797'518'506'684'895'950);
  f.set_nominal_fps(15);
  std::string error;
  if (!encodeFrame(image(w, h), e, 80, &f, &error)) throw std::runtime_error(error);
  return f;
}

msg::Tracks2D tracks() {
  msg::Tracks2D t;
  t.set_camera_id("cam1");
  t.set_tracker_id("tracker-cam1");
  t.set_frame_seq(7);
  t.set_capture_time_ns(1'797'518'506'684'895'950);
  t.set_width(640);
  t.set_height(480);
  for (int i = 0; i < 2; ++i) {
    auto* x = t.add_tracks();
    x->set_id(static_cast<std::uint32_t>(i + 1));
    x->mutable_box()->set_x(10 + 100 * i);
    x->mutable_box()->set_y(20);
    x->mutable_box()->set_w(30);
    x->mutable_box()->set_h(60);
    x->mutable_foot()->set_x(25 + 100 * i);
    x->mutable_foot()->set_y(80);
    x->mutable_velocity()->set_x(1.5);
    x->set_score(0.9);
    for (std::size_t b = 0; b < appearance::kBins; ++b) {
      x->mutable_appearance()->add_upper(1.0f / appearance::kBins);
      x->mutable_appearance()->add_lower(b == 0 ? 1.0f : 0.0f);
    }
    x->mutable_appearance()->set_weight(0.8f);
  }
  return t;
}

msg::Targets3D targets() {
  msg::Targets3D t;
  t.set_time_ns(1'797'518'506'684'895'950);
  auto* x = t.add_targets();
  x->set_global_id(3);
  x->mutable_position()->set_x(2.5);
  x->mutable_position()->set_y(-1);
  x->mutable_velocity()->set_x(0.8);
  for (int i = 0; i < 9; ++i) x->add_covariance(i % 4 == 0 ? 0.04 : 0.0);
  x->add_cameras("cam1");
  x->add_cameras("cam2");
  x->set_height_m(1.7);
  x->set_residual_px(2.5);
  auto* r = x->add_tracks();
  r->set_camera_id("cam1");
  r->set_track_id(4);
  r->set_reprojection_error_px(1.25);
  auto* c = t.add_cameras();
  c->set_camera_id("cam1");
  c->set_lag_ms(12.5);
  return t;
}

msg::Alarm alarm() {
  msg::Alarm a;
  a.set_alarm_id("r_gate/t1/1797518506684895950");
  a.set_rule_id("r_gate");
  a.set_rule_kind("tripwire");
  a.set_zone_id("gate");
  a.set_state(msg::RAISED);
  a.add_target_ids(1);
  a.mutable_where()->set_x(1);
  a.mutable_where()->set_y(2);
  a.set_message("target 1 crossed tripwire 'gate' a_to_b");
  a.mutable_evidence()->add_cameras("cam1");
  a.mutable_evidence()->set_snapshot_camera("cam1");
  a.mutable_evidence()->set_direction("a_to_b");
  a.mutable_evidence()->set_value(1);
  a.mutable_evidence()->set_threshold(0.5);
  auto* p = a.mutable_evidence()->add_path();
  p->set_x(0.5);
  p->set_y(1.5);
  return a;
}

msg::NodeStatus status() {
  msg::NodeStatus s;
  s.set_node_id("tracker-cam1");
  s.set_role("tracker");
  s.set_camera_id("cam1");
  s.set_host("host-a");
  s.set_state(msg::RUNNING);
  s.set_detail("ok");
  s.set_cpu_percent(12.5);
  s.set_latency_p50_ms(20);
  s.set_latency_p99_ms(45);
  auto* t = s.add_topics();
  t->set_topic("panoptes/frames");
  t->set_direction("sub");
  t->set_count(100);
  t->set_rate_hz(15);
  (*s.mutable_metrics())["fps"] = 15;
  return s;
}

msg::AlarmAck ack() {
  msg::AlarmAck a;
  a.set_ack_id("console-1-1797518506684895950-1");
  a.set_time_ns(1'797'518'506'684'895'950);
  a.set_alarm_id("r_gate/t1/1797518506684895950");
  a.set_kind(msg::ACKNOWLEDGE);
  a.set_user("operator");
  a.set_comment("seen on cam1\nguard sent");
  a.set_console_id("console-1");
  return a;
}

// Seeds of one topic (index = bus::Topic), each a serialized payload.
std::vector<std::pair<std::string, std::string>> payloads(int topic) {
  switch (static_cast<bus::Topic>(topic)) {
    case bus::Topic::Frames:
      return {{"gray", bytesOf(frame(msg::GRAY8, 8, 6))},
              {"bgr", bytesOf(frame(msg::BGR8, 4, 3))},
              {"jpeg", bytesOf(frame(msg::JPEG, 16, 8))}};
    case bus::Topic::Tracks2D: return {{"tracks", bytesOf(tracks())}};
    case bus::Topic::Targets3D: return {{"targets", bytesOf(targets())}};
    case bus::Topic::Alarms: return {{"alarm", bytesOf(alarm())}};
    case bus::Topic::Status: return {{"status", bytesOf(status())}};
    case bus::Topic::AlarmAcks: return {{"ack", bytesOf(ack())}};
  }
  return {};
}

// The frame codec harness's header: encoding, width, height, step.
std::string codecSeed(const msg::Frame& f) {
  std::string s(7, '\0');
  s[0] = static_cast<char>(f.encoding());
  auto put = [&](std::size_t i, std::uint32_t v) {
    s[i] = static_cast<char>(v >> 8);
    s[i + 1] = static_cast<char>(v & 0xff);
  };
  put(1, f.width());
  put(3, f.height());
  put(5, f.step());
  return s + f.data();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: make_seeds <corpus dir> <source root>\n";
    return 2;
  }
  const fs::path out = argv[1], root = argv[2];
  for (int t = 0; t < fuzz::kTopics; ++t) {
    const std::string topic(bus::spec(static_cast<bus::Topic>(t)).name.substr(9));  // "panoptes/" off
    for (const auto& [name, bytes] : payloads(t)) {
      // A seed is what a node really sends: the bus must take it.
      bus::RawSample raw;
      raw.key = "cam1";
      raw.payload = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      const std::string seed = topic + "-" + name;
      fuzz::forTopic(t, [&](auto& m) {
        if (auto why = bus::decodePayload(raw, &m); !why.empty())
          throw std::runtime_error("seed " + seed + " is refused: " + why);
      });
      const std::string selector(1, static_cast<char>(t));
      write(out / "payload" / (topic + "-" + name), selector + bytes);
      const auto* p = reinterpret_cast<const std::uint8_t*>(bytes.data());
      const std::string key = t == static_cast<int>(bus::Topic::Targets3D) ? "" : "cam1";
      const auto cdr = fuzz::encodeFastDds(key, 42, 1'797'518'506'684'895'950, 1'797'518'506'700'000'000, {p, bytes.size()});
      if (cdr.empty()) throw std::runtime_error("Fast DDS could not serialize an envelope");
      write(out / "envelope" / (topic + "-" + name), selector + bytesOf(cdr));
      // Regression: a non-CDR encapsulation header (first byte 0x3a) made
      // fastddsgen's deserialize throw past Fast DDS (std::terminate);
      // common/src/bus/fastdds_envelope_type.hpp.
      if (t == static_cast<int>(bus::Topic::Status)) {
        auto bad = cdr;
        bad[0] = 0x3a;
        write(out / "envelope" / "regress-bad-encapsulation", selector + bytesOf(bad));
      }
    }
  }
  for (const auto& f : {frame(msg::GRAY8, 8, 6), frame(msg::BGR8, 4, 3), frame(msg::JPEG, 16, 8), frame(msg::JPEG, 5, 3)})
    write(out / "frame_codec" / ("frame-" + std::to_string(f.width()) + "x" + std::to_string(f.height()) + "-" +
                                 msg::Encoding_Name(f.encoding())),
          codecSeed(f));
  for (const auto& f : {frame(msg::GRAY8, 8, 6), frame(msg::JPEG, 16, 8)})
    if (std::string why; decodeFrame(f, &why).empty()) throw std::runtime_error("a seed frame does not decode: " + why);
  // Config: the project's scenarios as they are (a node loads them as
  // sites), and the site of the standard one written as a plain Site.
  for (const auto& entry : fs::directory_iterator(root / "deploy" / "scenarios")) {
    if (entry.path().extension() != ".pbtxt") continue;
    auto text = config::readFile(entry.path(), nullptr);
    if (!text) throw std::runtime_error("cannot read " + entry.path().string());
    write(out / "config" / ("scenario-" + entry.path().filename().string()), *text);
    if (entry.path().filename() == "standard.pbtxt") {
      // The one the nodes run on as their site (the others' cameras are
      // calibrated by panoptes_site first; as seeds they reach the checks'
      // error paths).
      if (auto r = config::parseSite(*text, entry.path().string()); !r.ok()) throw std::runtime_error(r.errors.str());
      config::Scenario scenario;
      if (!google::protobuf::TextFormat::ParseFromString(*text, &scenario))
        throw std::runtime_error("standard.pbtxt does not parse");
      std::string site;
      google::protobuf::TextFormat::PrintToString(scenario.site(), &site);
      if (auto r = config::parseSite(site, "site-standard.pbtxt"); !r.ok()) throw std::runtime_error(r.errors.str());
      write(out / "config" / "site-standard.pbtxt", site);
    }
  }
  std::cout << "make_seeds: corpus written to " << out.string() << "\n";
  return 0;
}
