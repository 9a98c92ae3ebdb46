// FrameGate: what a frames consumer refuses before its queue, by reason, and
// the writer that holds a camera's channel (the nodes' wiring of it:
// tests/integration/frame_ingest_test.cpp).
#include "panoptes/common/frame_gate.hpp"

#include <gtest/gtest.h>

namespace panoptes {
namespace {

constexpr Nanos kS = kNsPerSecond;
constexpr Nanos kWall = 1'800'000'000 * kS;

msg::Frame frame(const std::string& camera, std::uint32_t w, std::uint32_t h, Nanos capture = kWall,
                 msg::Encoding e = msg::BGR8) {
  msg::Frame f;
  f.set_camera_id(camera);
  f.set_width(w);
  f.set_height(h);
  f.set_encoding(e);
  f.set_capture_time_ns(capture);
  return f;
}

FrameGate gate() {
  return FrameGate({{"cam1", FrameShape{msg::BGR8, 640, 480}}, {"cam2", FrameShape{msg::JPEG, 0, 0}}}, 0.5);
}

TEST(FrameGate, EachLieIsRefusedUnderItsReason) {
  FrameGate g = gate();
  EXPECT_EQ(g.admit(frame("cam1", 640, 480), "cam1", 7, kWall, 0), "");
  EXPECT_NE(g.admit(frame("cam1", 640, 480), "cam9", 7, kWall, 0).find("not a camera taken here"), std::string::npos);
  EXPECT_NE(g.admit(frame("cam2", 640, 480, kWall, msg::JPEG), "cam1", 7, kWall, 0).find("under the key of 'cam1'"),
            std::string::npos);
  EXPECT_NE(g.admit(frame("cam1", 1920, 1080), "cam1", 7, kWall, 0).find("sends 640x480"), std::string::npos);
  EXPECT_NE(g.admit(frame("cam1", 640, 480, kWall, msg::JPEG), "cam1", 7, kWall, 0).find("sends BGR8"), std::string::npos);
  EXPECT_NE(g.admit(frame("cam1", 640, 480, kWall + 2 * kS), "cam1", 7, kWall, 0).find("ahead of this host's clock"),
            std::string::npos);
  EXPECT_EQ(g.admit(frame("cam1", 640, 480, kWall + kS / 4), "cam1", 7, kWall, 0), "") << "within the skew";
  EXPECT_EQ(g.admit(frame("cam2", 1280, 720, kWall, msg::JPEG), "cam2", 8, kWall, 0), "") << "cam2: any size";
  const auto r = g.refusals();
  EXPECT_EQ(r.at("frames_camera"), 2u);
  EXPECT_EQ(r.at("frames_shape"), 2u);
  EXPECT_EQ(r.at("frames_ahead"), 1u);
  EXPECT_EQ(r.count("frames_writer"), 0u);
  EXPECT_EQ(g.refused(), 5u);
  std::map<std::string, double> m{{"refused.frames_ahead", 3}};
  g.addMetrics(m);
  EXPECT_EQ(m["refused.frames_ahead"], 4) << "added to what the node counted itself";
  EXPECT_EQ(m["refused.frames_shape"], 2);
}

TEST(FrameGate, ASecondWriterIsRefusedWhileTheHolderIsAliveAndTakenAfterItsSilence) {
  FrameGate g = gate();
  EXPECT_EQ(g.admit(frame("cam1", 640, 480), "cam1", 1, kWall, 0), "");
  EXPECT_NE(g.admit(frame("cam1", 640, 480), "cam1", 2, kWall, kS).find("another writer"), std::string::npos);
  EXPECT_EQ(g.admit(frame("cam1", 640, 480), "cam1", 1, kWall, 1900 * kS / 1000), "");
  // A lie of the holder does not keep its hold alive: 2 s after its last good frame, writer 2 takes over.
  EXPECT_NE(g.admit(frame("cam1", 320, 240), "cam1", 1, kWall, 3 * kS), "");
  EXPECT_EQ(g.admit(frame("cam1", 640, 480), "cam1", 2, kWall, 3900 * kS / 1000), "") << "a restarted camera";
  EXPECT_NE(g.admit(frame("cam1", 640, 480), "cam1", 1, kWall, 4 * kS), "");
  EXPECT_EQ(g.refusals().at("frames_writer"), 2u);
}

}  // namespace
}  // namespace panoptes
