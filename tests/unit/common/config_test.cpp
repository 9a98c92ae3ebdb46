// Config loading: a good file loads; each kind of bad file gives an error
// naming the place (file:line:column) and the field.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "panoptes/common/config.hpp"

namespace panoptes::config {
namespace {

constexpr const char* kGood = R"(name: "lab"
area_min_x: 0 area_min_y: 0 area_max_x: 12 area_max_y: 8
cameras {
  id: "cam1"
  file { path: "cam1.avi" }
  calibration {
    intrinsics { fx: 500 fy: 500 cx: 320 cy: 240 width: 640 height: 480 distortion: [0, 0, 0, 0] }
    extrinsics { rvec: [1.5, 0, 0] tvec: [0, 1, 5] }
  }
}
cameras {
  id: "cam2"
  synthetic {}
  calibration {
    intrinsics { fx: 500 fy: 500 cx: 320 cy: 240 }
    extrinsics { rotation: [1, 0, 0, 0, 1, 0, 0, 0, 1] tvec: [0, 0, 5] }
  }
  tracker { method: MATCH_SQDIFF_NORMED }
}
zones { id: "east" points { x: 6 y: 0 } points { x: 12 y: 0 } points { x: 12 y: 8 } points { x: 6 y: 8 } }
tripwires { id: "door" a { x: 0 y: 4 } b { x: 2 y: 4 } }
rules { id: "r-east" kind: RULE_ZONE_INTRUSION zone: "east" }
rules { id: "r-door" kind: RULE_TRIPWIRE tripwire: "door" direction: A_TO_B }
sinks { log {} }
sinks { jsonl { path: "alarms.jsonl" } rules: "r-east" }
dds { vendor: "fastdds" domain_id: 3 }
)";

LoadResult parse(const std::string& text) { return parseSite(text, "site.pbtxt", "/etc/panoptes"); }

// The diagnostics as one string, for failure messages.
std::string all(const LoadResult& r) { return r.errors.str(); }

// Expects exactly one error whose field contains `field`, at `line`.
void expectError(const std::string& text, const std::string& field, int line, const std::string& words) {
  LoadResult r = parse(text);
  ASSERT_FALSE(r.ok()) << "accepted:\n" << text;
  bool found = false;
  for (const auto& d : r.errors.items()) {
    if (d.field.find(field) == std::string::npos) continue;
    found = true;
    EXPECT_EQ(d.file, "site.pbtxt");
    EXPECT_EQ(d.line, line) << d.str();
    EXPECT_GT(d.column, 0) << d.str();
    EXPECT_NE(d.message.find(words), std::string::npos) << d.str();
    EXPECT_NE(d.str().find("site.pbtxt:" + std::to_string(line) + ":"), std::string::npos) << d.str();
  }
  EXPECT_TRUE(found) << "no error naming field '" << field << "' in:\n" << all(r);
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

TEST(Config, GoodFileLoads) {
  LoadResult r = parse(kGood);
  ASSERT_TRUE(r.ok()) << all(r);
  const Site& s = r.site->site;
  EXPECT_EQ(s.cameras_size(), 2);
  EXPECT_EQ(s.dds().vendor(), "fastdds");
  EXPECT_EQ(r.site->resolve("cam1.avi"), "/etc/panoptes/cam1.avi");
  EXPECT_EQ(r.site->resolve("/abs/x.avi"), "/abs/x.avi");
  // Defaults come from the schema.
  EXPECT_EQ(s.tracker().blur_kernel(), 5);
  EXPECT_DOUBLE_EQ(s.fusion().sync_window_s(), 0.05);
  // Per-camera tracker settings merge over the site's.
  const Camera* cam2 = findCamera(s, "cam2");
  ASSERT_NE(cam2, nullptr);
  EXPECT_EQ(trackerFor(s, *cam2).method(), MATCH_SQDIFF_NORMED);
  EXPECT_EQ(trackerFor(s, *findCamera(s, "cam1")).method(), TrackerConfig().method()) << "the schema default";
  EXPECT_EQ(findCamera(s, "nope"), nullptr);
}

TEST(Config, SyntaxErrorNamesLineAndField) {
  // Line 5: the closing brace of `file` is missing its field's value.
  expectError(replace(kGood, R"(file { path: "cam1.avi" })", R"(file { path: })"), "path", 5, "Expected string");
}

TEST(Config, UnknownFieldIsRefused) {
  expectError(replace(kGood, "fx: 500 fy: 500 cx: 320 cy: 240 width", "fx: 500 fyy: 500 cx: 320 cy: 240 width"), "fyy", 7,
              "no field named");
}

TEST(Config, WrongTypeNamesTheField) {
  expectError(replace(kGood, "domain_id: 3", "domain_id: \"three\""), "domain_id", 26, "Expected integer");
}

TEST(Config, DuplicateCameraId) {
  expectError(replace(kGood, "id: \"cam2\"", "id: \"cam1\""), "cameras[1].id", 12, "duplicate camera id 'cam1'");
}

TEST(Config, FrameEncodingPerCamera) {
  // JPEG with its quality, chosen per camera; a quality out of range or
  // an encoding left unspecified is named with its line.
  EXPECT_TRUE(parse(replace(kGood, "synthetic {}", "synthetic {} encoding: FRAME_JPEG jpeg_quality: 85")).ok());
  expectError(replace(kGood, "synthetic {}", "synthetic {}\n  encoding: FRAME_JPEG jpeg_quality: 0"),
              "cameras[1].jpeg_quality", 14, "must be within 1..100 (is 0)");
  expectError(replace(kGood, "synthetic {}", "synthetic {}\n  encoding: FRAME_ENCODING_UNSPECIFIED"),
              "cameras[1].encoding", 14, "FRAME_JPEG");
}

TEST(Config, CaptureFrozenSettingsMustNotBeNegative) {
  const std::string capture = "capture { url: \"rtsp://127.0.0.1:8554/x\" frozen_after_s: 0 frozen_max_difference: 0.2 }";
  EXPECT_TRUE(parse(replace(kGood, "synthetic {}", capture)).ok()) << "0 (never frozen) is allowed";
  expectError(replace(kGood, "synthetic {}", "capture { url: \"rtsp://127.0.0.1:8554/x\" frozen_after_s: -1 }"),
              "cameras[1].capture.frozen_after_s", 13, "must not be negative");
  expectError(replace(kGood, "synthetic {}", "capture { url: \"rtsp://127.0.0.1:8554/x\" frozen_max_difference: -0.1 }"),
              "cameras[1].capture.frozen_max_difference", 13, "must not be negative");
}

TEST(Config, ZoneWithTwoPoints) {
  expectError(replace(kGood, " points { x: 12 y: 8 } points { x: 6 y: 8 }", ""), "zones[0].points", 20, "at least 3 points");
}

TEST(Config, SelfIntersectingZone) {
  // A bow tie: (6,0) (12,8) (12,0) (6,8).
  expectError(replace(kGood, "points { x: 12 y: 0 } points { x: 12 y: 8 }", "points { x: 12 y: 8 } points { x: 12 y: 0 }"),
              "zones[0].points", 20, "intersects itself");
}

TEST(Config, MissingCalibration) {
  std::string text = kGood;
  const auto b = text.find("  calibration {\n    intrinsics { fx: 500 fy: 500 cx: 320 cy: 240 }");
  const auto e = text.find("  tracker {");
  text.erase(b, e - b);
  expectError(text, "cameras[1].calibration", 11, "has no calibration");
  // A site without 3-D may do without.
  EXPECT_TRUE(parse("require_calibration: false\n" + text).ok());
}

TEST(Config, RotationThatIsNotARotation) {
  expectError(replace(kGood, "rotation: [1, 0, 0, 0, 1, 0, 0, 0, 1]", "rotation: [2, 0, 0, 0, 1, 0, 0, 0, 1]"),
              "cameras[1].calibration.extrinsics.rotation", 16, "not a rotation");
}

TEST(Config, BadIntrinsics) {
  expectError(replace(kGood, "fx: 500 fy: 500 cx: 320 cy: 240 width", "fx: -5 fy: 500 cx: 320 cy: 240 width"),
              "cameras[0].calibration.intrinsics.fx", 7, "greater than 0");
  expectError(replace(kGood, "distortion: [0, 0, 0, 0]", "distortion: [0, 0, 0]"), "intrinsics.distortion", 7,
              "distortion coefficients");
}

TEST(Config, RuleNamingUnknownZone) {
  expectError(replace(kGood, "zone: \"east\"", "zone: \"west\""), "rules[0].zone", 22, "unknown zone 'west'");
}

// Ids: 1-64 of letters, digits, '_', '.', '-', the first a letter or digit.
TEST(Config, IdsAreShortPlainNames) {
  for (const std::string& id : std::vector<std::string>{"r", "r-door", "R_2.b", std::string(64, 'a')})
    EXPECT_TRUE(parse(replace(kGood, "id: \"r-door\"", "id: \"" + id + "\"")).ok()) << id;
  for (const std::string& id : std::vector<std::string>{"-east", "_r", ".r", "r east", "r/east", "r\u00e9", std::string(65, 'a')})
    expectError(replace(kGood, "id: \"r-door\"", "id: \"" + id + "\""), "rules[1].id", 23, "must be 1-64 letters");
}

// Schedules: HH:MM from 00:00 to 23:59, two digits each.
TEST(Config, ScheduleTimesAreHoursAndMinutes) {
  auto with = [](const std::string& start) {
    return replace(kGood, "zone: \"east\" }", "zone: \"east\" schedule { start: \"" + start + "\" end: \"07:00\" } }");
  };
  for (const char* ok : {"00:00", "09:59", "19:30", "23:59"}) EXPECT_TRUE(parse(with(ok)).ok()) << ok << all(parse(with(ok)));
  for (const char* bad : {"24:00", "29:00", "19:60", "7:05", "07:5", "07-05", "07:05 ", "", "ab:cd"})
    expectError(with(bad), "rules[0].schedule[0].start", 22, "must be HH:MM");
}

// The alarm rules are checked here only (alarm::Engine::create runs the
// same checkAlarmRules), so each problem has its file and line.
TEST(Config, CrowdingHysteresisIsAFractionOfMaxCount) {
  const std::string crowd = "rules { id: \"r-east\" kind: RULE_CROWDING zone: \"east\" max_count: 4 hysteresis: ";
  expectError(replace(kGood, "rules { id: \"r-east\" kind: RULE_ZONE_INTRUSION zone: \"east\" }", crowd + "1.5 }"),
              "rules[0].hysteresis", 22, "fraction of max_count, within [0, 1] (is 1.5)");
  // 1: the crowd ends when the zone is empty.
  const LoadResult r = parse(replace(kGood, "rules { id: \"r-east\" kind: RULE_ZONE_INTRUSION zone: \"east\" }", crowd + "1 }"));
  EXPECT_TRUE(r.ok()) << all(r);
  // Metres elsewhere: a zone rule's hysteresis may be more than 1.
  const LoadResult zone = parse(replace(kGood, "zone: \"east\" }", "zone: \"east\" hysteresis: 1.5 }"));
  EXPECT_TRUE(zone.ok()) << all(zone);
}

TEST(Config, AKindsOwnSettingIsCheckedOnRulesOfThatKind) {
  expectError(replace(kGood, "RULE_ZONE_INTRUSION zone: \"east\" }", "RULE_LOITERING zone: \"east\" dwell_s: 0 }"),
              "rules[0].dwell_s", 22, "greater than 0");
  // dwell_s means nothing to a zone intrusion, speed_mps nothing to a tripwire.
  const LoadResult r = parse(replace(replace(kGood, "zone: \"east\" }", "zone: \"east\" dwell_s: 0 }"),
                                     "direction: A_TO_B", "direction: A_TO_B speed_mps: -1"));
  EXPECT_TRUE(r.ok()) << all(r);
}

TEST(Config, RuleNumbersAndTripwireEndsMustBeFinite) {
  expectError(replace(kGood, "zone: \"east\" }", "zone: \"east\" debounce_s: inf }"), "rules[0].debounce_s", 22,
              "finite");
  expectError(replace(kGood, "a { x: 0 y: 4 }", "a { x: nan y: 4 }"), "tripwires[0].a.x", 21, "finite");
}

TEST(Config, SinkNamingUnknownRule) {
  expectError(replace(kGood, "rules: \"r-east\"", "rules: \"r-nope\""), "sinks[1].rules[0]", 25, "unknown rule");
}

TEST(Config, SinkOutboxSettingsAreChecked) {
  // Line 25: the jsonl sink (line 24: the log sink).
  expectError(replace(kGood, "rules: \"r-east\"", "rules: \"r-east\" outbox { max_bytes: 100 }"),
              "sinks[1].outbox.max_bytes", 25, "at least 4096");
  expectError(replace(kGood, "rules: \"r-east\"", "rules: \"r-east\" outbox { retry_s: 5 retry_max_s: 1 }"),
              "sinks[1].outbox.retry_max_s", 25, "at least retry_s");
  expectError(replace(kGood, "rules: \"r-east\"", "rules: \"r-east\" outbox { max_age_s: -1 }"),
              "sinks[1].outbox.max_age_s", 25, "negative");
  expectError(replace(kGood, "sinks { log {} }", "sinks { log {} outbox {} }"), "sinks[0].outbox", 24,
              "no outbox");
  expectError(replace(kGood, "rules: \"r-east\" }", "rules: \"r-east\" outbox { dir: \"o\" } }\n"
                                                    "sinks { jsonl { path: \"b.jsonl\" } outbox { dir: \"o\" } }"),
              "sinks[2].outbox.dir", 26, "another sink's outbox");
}

TEST(Config, SinkSecretsAreNeverSentInClearNorWrittenInTheSite) {
  const std::string sink = "sinks { log {} }";
  auto with = [&](const std::string& extra) { return replace(kGood, sink, sink + " " + extra); };
  expectError(with("sinks { webhook { url: \"http://alarms.example:8080/in\" auth_header_file: \"token\" } }"),
              "sinks[1].webhook.auth_header_file", 24, "sent in clear to 'alarms.example'");
  expectError(with("sinks { webhook { url: \"https://ops:hunter2@alarms.example/in\" } }"), "sinks[1].webhook.url", 24,
              "holds a password");
  expectError(with("sinks { webhook { url: \"ftp://alarms.example/in\" } }"), "sinks[1].webhook.url", 24,
              "http:// or https://");
  expectError(with("sinks { webhook { url: \"http://alarms.example/in\" tls { ca_file: \"ca.pem\" } } }"),
              "sinks[1].webhook.tls", 24, "https://");
  expectError(with("sinks { mqtt { host: \"broker.example\" username: \"u\" password_file: \"pw\" } }"),
              "sinks[1].mqtt.password_file", 24, "set mqtt.tls");
  expectError(with("sinks { mqtt { username: \"u\" } }"), "sinks[1].mqtt.username", 24, "password_file");
  expectError(with("sinks { mqtt { tls { certificate_file: \"c.pem\" } } }"), "sinks[1].mqtt.tls.certificate_file", 24,
              "key_file");
  // What is fine: secrets over TLS, or to a receiver on this host.
  for (const char* ok :
       {"sinks { webhook { url: \"https://alarms.example/in\" auth_header_file: \"t\" hmac_secret_file: \"k\" } }",
        "sinks { webhook { url: \"http://127.0.0.1:8080/in\" auth_header_file: \"t\" } }",
        "sinks { mqtt { host: \"broker.example\" port: 8883 tls {} username: \"u\" password_file: \"pw\" } }",
        "sinks { mqtt { username: \"u\" password_file: \"pw\" } }"}) {
    const LoadResult r = parse(with(std::string(ok)));
    EXPECT_TRUE(r.ok()) << ok << "\n" << all(r);
  }
}

TEST(Config, BadVendor) {
  expectError(replace(kGood, "vendor: \"fastdds\"", "vendor: \"opendds\""), "dds.vendor", 26, "fastdds or cyclonedds");
}

TEST(Config, ClockSkewBoundIsHalfASecondByDefaultAndChecked) {
  const LoadResult good = parse(kGood);
  ASSERT_TRUE(good.ok()) << all(good);
  EXPECT_DOUBLE_EQ(good.site->site.max_clock_ahead_s(), 0.5);
  expectError(replace(kGood, "dds { vendor", "max_clock_ahead_s: 0\ndds { vendor"), "max_clock_ahead_s", 26,
              "within (0, 10]");
  expectError(replace(kGood, "dds { vendor", "max_clock_ahead_s: 3600\ndds { vendor"), "max_clock_ahead_s", 26,
              "within (0, 10]");
}

TEST(Config, MissingFileIsNamed) {
  LoadResult r = loadSite("/nonexistent/site.pbtxt");
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.errors.items().size(), 1u);
  EXPECT_EQ(r.errors.items()[0].str(), "/nonexistent/site.pbtxt: file does not exist");
}

TEST(Config, EveryErrorIsReportedNotJustTheFirst) {
  std::string text = replace(kGood, "id: \"cam2\"", "id: \"cam1\"");
  text = replace(text, "zone: \"east\"", "zone: \"west\"");
  LoadResult r = parse(text);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.errors.items().size(), 2u) << all(r);
}

TEST(Config, ScenarioFileStandsInForASite) {
  const std::string scenario = "name: \"s\"\nseed: 3\nsite {\n" + std::string(kGood) + "}\n";
  LoadResult r = parse(replace(scenario, "  synthetic {}\n", ""));
  ASSERT_TRUE(r.ok()) << all(r);
  const Camera* cam2 = findCamera(r.site->site, "cam2");
  ASSERT_TRUE(cam2 && cam2->has_synthetic()) << "a camera without source renders the scenario";
  EXPECT_EQ(cam2->synthetic().scenario(), "site.pbtxt");
  // Errors inside the embedded site name the nested field and its line.
  LoadResult bad = parse(replace(scenario, "id: \"cam2\"", "id: \"cam1\""));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.errors.items()[0].field, "site.cameras[1].id");
  EXPECT_EQ(bad.errors.items()[0].line, 15);
}

}  // namespace
}  // namespace panoptes::config
