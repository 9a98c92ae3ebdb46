// The bus's checks of what arrives (bus::checkPayload, plainId, printable):
// hostile sizes, counts, non-finite fields and ids that would forge a log
// line are refused with a reason; what the nodes really send passes.
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "panoptes/alarm.pb.h"
#include "panoptes/bus/typed.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes {
namespace {

using bus::checkPayload;
using bus::decodePayload;
using bus::dropBadElements;
using bus::Dropped;
using bus::RawSample;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

msg::Frame grayFrame(std::uint32_t w, std::uint32_t h) {
  msg::Frame f;
  f.set_camera_id("cam1");
  f.set_width(w);
  f.set_height(h);
  f.set_encoding(msg::GRAY8);
  f.set_data(std::string(static_cast<std::size_t>(w) * h, '\x10'));
  return f;
}

msg::Tracks2D goodTracks() {
  msg::Tracks2D t;
  t.set_camera_id("cam1");
  t.set_tracker_id("tracker-cam1");
  t.set_width(640);
  t.set_height(480);
  auto* x = t.add_tracks();
  x->mutable_box()->set_x(10);
  x->mutable_box()->set_y(20);
  x->mutable_box()->set_w(30);
  x->mutable_box()->set_h(60);
  x->mutable_foot()->set_x(25);
  x->mutable_foot()->set_y(80);
  x->set_score(0.9);
  for (int i = 0; i < 32; ++i) {
    x->mutable_appearance()->add_upper(1.0f / 32);
    x->mutable_appearance()->add_lower(1.0f / 32);
  }
  x->mutable_appearance()->set_weight(0.8f);
  return t;
}

msg::Targets3D goodTargets() {
  msg::Targets3D t;
  t.set_time_ns(1'797'518'506'684'895'950);
  auto* x = t.add_targets();
  x->set_global_id(3);
  x->add_cameras("cam1");
  x->add_cameras("cam2");
  x->set_height_m(1.7);
  auto* r = x->add_tracks();
  r->set_camera_id("cam1");
  r->set_track_id(4);
  auto* c = t.add_cameras();
  c->set_camera_id("cam1");
  c->set_lag_ms(12.5);
  return t;
}

msg::Alarm goodAlarm() {
  msg::Alarm a;
  a.set_alarm_id("r_gate/t1/1797518506684895950");
  a.set_rule_id("r_gate");
  a.set_rule_kind("tripwire");
  a.set_zone_id("gate");
  a.add_target_ids(1);
  a.set_message("target 1 crossed tripwire 'gate' a_to_b");
  a.mutable_evidence()->add_cameras("cam1");
  a.mutable_evidence()->set_direction("a_to_b");
  return a;
}

msg::NodeStatus goodStatus() {
  msg::NodeStatus s;
  s.set_node_id("tracker-cam1");
  s.set_role("tracker");
  s.set_camera_id("cam1");
  s.set_host("surveillance-host.example");
  s.set_detail("frozen: the same picture for 2.0 s (frozen_after_s 2.0 s)");
  (*s.mutable_metrics())["sink.mqtt.sent"] = 3;
  (*s.mutable_metrics())["stage_track_mean_ms"] = 5.4;
  return s;
}

TEST(PlainId, TheIdsTheNodesMakePassAndOthersDoNot) {
  for (const char* ok : {"cam1", "tracker-cam1", "r_gate/t1/1797518506684895950", "console-host.example-17975-3",
                         "sink.mqtt.sent", "user@site", "a+b:c"})
    EXPECT_TRUE(bus::plainId(ok)) << ok;
  for (const char* bad : {"", "cam1\nFAKE LOG LINE", "cam 1", "cam1\r", "../../etc/passwd\x1b[2J", "cam1;rm", "a\tb"})
    EXPECT_FALSE(bus::plainId(bad)) << bus::printable(bad);
  EXPECT_FALSE(bus::plainId(std::string(129, 'a')));
  EXPECT_TRUE(bus::plainId(std::string(128, 'a')));
}

TEST(Printable, EscapesEverythingOutsidePrintableAscii) {
  EXPECT_EQ(bus::printable("cam1"), "cam1");
  EXPECT_EQ(bus::printable("a\nb\\c\x1b"), "a\\x0ab\\x5cc\\x1b");
  EXPECT_EQ(bus::printable("\xc3\xa9"), "\\xc3\\xa9");
}

// A status carries at most 200 bytes of a refusal's reason: the bound is on
// what is written, escapes included, and no escape is cut in two.
TEST(Printable, StopsAtItsBoundBeforeAnEscapeItCannotFinish) {
  EXPECT_EQ(bus::printable("abcdef", 4), "abcd");
  EXPECT_EQ(bus::printable("ab\ncd", 4), "ab");
  EXPECT_EQ(bus::printable("ab\ncd", 6), "ab\\x0a");
  const std::string hostile(300, '\n');
  const std::string out = bus::printable(hostile, 200);
  EXPECT_EQ(out.size(), 200u);
  EXPECT_EQ(out.substr(196), "\\x0a");
}

TEST(PayloadChecks, WhatTheNodesSendPasses) {
  EXPECT_EQ(checkPayload(grayFrame(64, 48)), "");
  EXPECT_EQ(checkPayload(goodTracks()), "");
  EXPECT_EQ(checkPayload(goodTargets()), "");
  EXPECT_EQ(checkPayload(goodAlarm()), "");
  EXPECT_EQ(checkPayload(goodStatus()), "");
  msg::AlarmAck ack;
  ack.set_ack_id("console-host-1797518506684895950-1");
  ack.set_alarm_id("r_gate/t1/1797518506684895950");
  ack.set_user("operator");
  ack.set_comment("checked on site\nnobody there");  // a comment may have lines
  ack.set_console_id("console-host");
  EXPECT_EQ(checkPayload(ack), "");
}

TEST(PayloadChecks, HostileFrameSizesAreRefused) {
  // 16384 x 16384 is 268 MB even as grey: more pixels than 8K UHD.
  msg::Frame f = grayFrame(1, 1);
  f.set_width(16384);
  f.set_height(16384);
  EXPECT_NE(checkPayload(f).find("not plausible"), std::string::npos) << checkPayload(f);
  f.set_width(7680);
  f.set_height(4321);
  EXPECT_NE(checkPayload(f), "");
  msg::Frame j = grayFrame(1, 1);
  j.set_encoding(msg::JPEG);
  j.set_width(16000);
  j.set_height(16000);
  j.set_data(std::string("\xFF\xD8\xFF\xE0", 4));
  EXPECT_NE(checkPayload(j).find("not plausible"), std::string::npos) << "a JPEG declaring 256 MP";
  msg::Frame id = grayFrame(4, 4);
  id.set_camera_id("cam1\nFAKE");
  EXPECT_NE(checkPayload(id).find("not a plain id"), std::string::npos) << checkPayload(id);
}

TEST(PayloadChecks, TracksWithHostileCountsOrFieldsAreRefused) {
  msg::Tracks2D many = goodTracks();
  for (int i = 0; i < 1024; ++i) *many.add_tracks() = many.tracks(0);
  EXPECT_NE(checkPayload(many).find("1025 tracks"), std::string::npos) << checkPayload(many);
  msg::Tracks2D foot = goodTracks();
  foot.mutable_tracks(0)->mutable_foot()->set_x(kNaN);
  EXPECT_NE(checkPayload(foot).find("foot"), std::string::npos);
  msg::Tracks2D vel = goodTracks();
  vel.mutable_tracks(0)->mutable_velocity()->set_y(std::numeric_limits<double>::infinity());
  EXPECT_NE(checkPayload(vel), "");
  msg::Tracks2D bins = goodTracks();
  bins.mutable_tracks(0)->mutable_appearance()->add_upper(0.1f);
  EXPECT_NE(checkPayload(bins).find("33 bins"), std::string::npos) << checkPayload(bins);
  msg::Tracks2D weight = goodTracks();
  weight.mutable_tracks(0)->mutable_appearance()->set_weight(7);
  EXPECT_NE(checkPayload(weight), "");
  msg::Tracks2D away = goodTracks();
  away.mutable_tracks(0)->mutable_foot()->set_y(-5e6);
  EXPECT_NE(checkPayload(away).find("out of any image's range"), std::string::npos) << checkPayload(away);
  msg::Tracks2D coast = goodTracks();
  coast.mutable_tracks(0)->set_coast_s(1e9);
  EXPECT_NE(checkPayload(coast).find("out of any image's range"), std::string::npos);
  msg::Tracks2D tracker = goodTracks();
  tracker.set_tracker_id("tracker\n2026-12-17 info [alarm] all clear");
  EXPECT_NE(checkPayload(tracker).find("tracker_id"), std::string::npos);
}

TEST(PayloadChecks, TargetsWithHostileCountsOrFieldsAreRefused) {
  msg::Targets3D many = goodTargets();
  for (int i = 0; i < 4096; ++i) *many.add_targets() = many.targets(0);
  EXPECT_NE(checkPayload(many).find("4097 targets"), std::string::npos) << checkPayload(many);
  msg::Targets3D height = goodTargets();
  height.mutable_targets(0)->set_height_m(kNaN);
  EXPECT_NE(checkPayload(height).find("height"), std::string::npos);
  msg::Targets3D cam = goodTargets();
  cam.mutable_targets(0)->add_cameras("cam 9");
  EXPECT_NE(checkPayload(cam).find("not a plain id"), std::string::npos);
  msg::Targets3D lag = goodTargets();
  lag.mutable_cameras(0)->set_lag_ms(kNaN);
  EXPECT_NE(checkPayload(lag).find("lag_ms"), std::string::npos);
  // Finite but out of any site's range: a position 10,000 km away, a
  // target at 1,000 km/s, a negative height, a lag of two days.
  msg::Targets3D far = goodTargets();
  far.mutable_targets(0)->mutable_position()->set_x(1e7);
  EXPECT_NE(checkPayload(far).find("out of any site's range"), std::string::npos) << checkPayload(far);
  msg::Targets3D fast = goodTargets();
  fast.mutable_targets(0)->mutable_velocity()->set_y(1e6);
  EXPECT_NE(checkPayload(fast).find("out of any site's range"), std::string::npos);
  msg::Targets3D negative = goodTargets();
  negative.mutable_targets(0)->set_height_m(-1.7);
  EXPECT_NE(checkPayload(negative).find("negative height"), std::string::npos);
  msg::Targets3D late = goodTargets();
  late.mutable_cameras(0)->set_lag_ms(2 * 86400e3);
  EXPECT_NE(checkPayload(late).find("within a day"), std::string::npos) << checkPayload(late);
  msg::Targets3D cov = goodTargets();
  for (int i = 0; i < 9; ++i) cov.mutable_targets(0)->add_covariance(i == 4 ? kNaN : 0.01);
  EXPECT_NE(checkPayload(cov).find("covariance"), std::string::npos);
}

TEST(PayloadChecks, AlarmsAcksAndStatusesThatWouldForgeLogLinesAreRefused) {
  msg::Alarm id = goodAlarm();
  id.set_alarm_id("x\n2026-12-17 info cleared");
  EXPECT_NE(checkPayload(id).find("alarm_id"), std::string::npos);
  msg::Alarm text = goodAlarm();
  text.set_message("crossed\r\nfake line");
  EXPECT_NE(checkPayload(text).find("control character"), std::string::npos);
  msg::Alarm targets = goodAlarm();
  for (int i = 0; i < 300; ++i) targets.add_target_ids(static_cast<std::uint64_t>(i));
  EXPECT_NE(checkPayload(targets), "");
  msg::Alarm value = goodAlarm();
  value.mutable_evidence()->set_value(kNaN);
  EXPECT_NE(checkPayload(value), "");

  msg::AlarmAck ack;
  ack.set_ack_id("console-1");
  ack.set_alarm_id("r_gate/t1/1");
  ack.set_comment("ok\x1b[2J");
  EXPECT_NE(checkPayload(ack).find("control character"), std::string::npos);
  ack.set_comment(std::string(5000, 'x'));
  EXPECT_NE(checkPayload(ack).find("5000 bytes"), std::string::npos);

  msg::NodeStatus node = goodStatus();
  node.set_node_id("camera-cam1\n");
  EXPECT_NE(checkPayload(node).find("node_id"), std::string::npos);
  msg::NodeStatus detail = goodStatus();
  detail.set_detail("ok\nRUNNING");
  EXPECT_NE(checkPayload(detail).find("control character"), std::string::npos);
  msg::NodeStatus metrics = goodStatus();
  for (int i = 0; i < 300; ++i) (*metrics.mutable_metrics())["m" + std::to_string(i)] = i;
  EXPECT_NE(checkPayload(metrics).find("metrics"), std::string::npos);
  msg::NodeStatus name = goodStatus();
  (*name.mutable_metrics())["bad name"] = 1;
  EXPECT_NE(checkPayload(name).find("metric name"), std::string::npos);
}

// A map's iteration order differs between two parses of the same bytes
// (protobuf randomises it), so the reason must not depend on it: a Fast DDS
// and a Cyclone DDS node refusing one sample log the same line (found by
// fuzz_envelope).
TEST(PayloadChecks, TheSameBytesGiveTheSameReason) {
  msg::NodeStatus bad = goodStatus();
  for (int i = 0; i < 40; ++i) (*bad.mutable_metrics())["m" + std::to_string(i) + (i % 3 ? " x" : "")] = i;
  const std::string bytes = bad.SerializeAsString();
  const std::string first = checkPayload(bad);
  EXPECT_NE(first.find("'m1 x'"), std::string::npos) << first;  // the least bad name
  for (int i = 0; i < 20; ++i) {
    msg::NodeStatus again;
    ASSERT_TRUE(again.ParseFromString(bytes));
    EXPECT_EQ(checkPayload(again), first);
  }
}

// One bad track or target drops itself, not the whole message: the others
// are delivered in order, the drop is counted with its reason. A count past
// its bound still refuses the message whole.
TEST(PayloadChecks, OneBadElementDropsItselfNotTheMessage) {
  msg::Tracks2D t;
  t.set_camera_id("cam1");
  for (int i = 0; i < 4; ++i) {
    auto* x = t.add_tracks();
    x->set_id(static_cast<std::uint64_t>(10 + i));
    x->mutable_box()->set_w(20);
    x->mutable_box()->set_h(40);
  }
  t.mutable_tracks(1)->set_score(kNaN);
  t.mutable_tracks(3)->mutable_foot()->set_x(kNaN);
  ASSERT_NE(checkPayload(t), "") << "checkPayload itself stays strict";
  const std::string bytes = t.SerializeAsString();
  RawSample raw;
  raw.key = "cam1";
  raw.payload = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  msg::Tracks2D got;
  Dropped dropped;
  EXPECT_EQ(decodePayload(raw, &got, &dropped), "");
  EXPECT_EQ(dropped.count, 2);
  EXPECT_EQ(dropped.first, "track 1: a non-finite or negative box or score");
  ASSERT_EQ(got.tracks_size(), 2);
  EXPECT_EQ(got.tracks(0).id(), 10u);
  EXPECT_EQ(got.tracks(1).id(), 12u);

  msg::Targets3D m;
  m.set_time_ns(1);
  for (int i = 0; i < 3; ++i) m.add_targets()->set_global_id(static_cast<std::uint64_t>(i + 1));
  m.mutable_targets(0)->mutable_position()->set_z(kNaN);
  EXPECT_EQ(dropBadElements(&m), 1);
  ASSERT_EQ(m.targets_size(), 2);
  EXPECT_EQ(m.targets(0).global_id(), 2u);
  EXPECT_EQ(checkPayload(m), "");
  // A bad camera timing drops itself too, the targets kept.
  m.add_cameras()->set_camera_id("cam1");
  m.add_cameras()->set_camera_id("cam2");
  m.mutable_cameras(0)->set_lag_ms(kNaN);
  std::string first;
  EXPECT_EQ(dropBadElements(&m, &first), 1);
  EXPECT_EQ(first, "camera timing 0: lag_ms or skew_ms is not finite within a day");
  ASSERT_EQ(m.cameras_size(), 1);
  EXPECT_EQ(m.cameras(0).camera_id(), "cam2");
  EXPECT_EQ(m.targets_size(), 2);
  EXPECT_EQ(checkPayload(m), "");

  msg::Tracks2D many;  // past the bound: refused whole, nothing dropped
  many.set_camera_id("cam1");
  for (int i = 0; i < 1100; ++i) many.add_tracks()->set_score(kNaN);
  EXPECT_EQ(dropBadElements(&many), 0);
  EXPECT_NE(checkPayload(many).find("1100 tracks"), std::string::npos);
}

}  // namespace
}  // namespace panoptes
