// /metrics: Prometheus text format, names by Prometheus conventions, the
// figures from the nodes' statuses and the console's own observations.
#include <gtest/gtest.h>

#include <regex>
#include <set>
#include <sstream>

#include "panoptes/console/metrics.hpp"

namespace panoptes::console {
namespace {

constexpr Nanos kS = kNsPerSecond;
constexpr Nanos kT0 = 1'800'000'000 * kS;

struct Sample {
  std::string name, labels;
  double value = 0;
};

// Parses the text format strictly enough to catch a malformed line: HELP
// and TYPE before each family's samples, every sample of a declared family.
std::vector<Sample> parse(const std::string& text, std::map<std::string, std::string>* types) {
  static const std::regex sample(R"(^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{([a-zA-Z_][a-zA-Z0-9_]*="(\\.|[^"\\])*",?)*\})? (\S+)$)");
  std::vector<Sample> out;
  std::istringstream in(text);
  std::string line, help_of;
  while (std::getline(in, line)) {
    if (line.rfind("# HELP ", 0) == 0) {
      help_of = line.substr(7, line.find(' ', 7) - 7);
      continue;
    }
    if (line.rfind("# TYPE ", 0) == 0) {
      std::istringstream t(line.substr(7));
      std::string name, type;
      t >> name >> type;
      EXPECT_EQ(name, help_of) << "TYPE without HELP: " << line;
      (*types)[name] = type;
      continue;
    }
    std::smatch m;
    if (!std::regex_match(line, m, sample)) {
      ADD_FAILURE() << "malformed sample line: " << line;
      continue;
    }
    std::string family = m[1];
    for (const char* suffix : {"_bucket", "_sum", "_count"})
      if (!types->count(family) && family.size() > std::strlen(suffix) && family.ends_with(suffix))
        family = family.substr(0, family.size() - std::strlen(suffix));
    EXPECT_TRUE(types->count(family)) << "sample of an undeclared family: " << line;
    out.push_back({m[1], m[2], std::stod(m[5].str() == "+Inf" ? "inf" : m[5].str())});
  }
  return out;
}

double value(const std::vector<Sample>& s, const std::string& name, const std::string& labels) {
  for (const auto& x : s)
    if (x.name == name && x.labels == labels) return x.value;
  ADD_FAILURE() << "no sample " << name << labels;
  return -1;
}

SiteState fedState() {
  config::Site site;
  site.add_cameras()->set_id("cam1");
  site.add_cameras()->set_id("cam2");
  SiteState st(siteMap(site, {}), settingsFrom(site), kT0);
  msg::NodeStatus cam;
  cam.set_node_id("camera-cam1");
  cam.set_role("camera");
  cam.set_state(msg::RUNNING);
  cam.set_cpu_percent(12.5);
  cam.set_rss_bytes(50'000'000);
  cam.set_dds_vendor("cyclonedds");
  (*cam.mutable_metrics())["frames"] = 450;
  (*cam.mutable_metrics())["fps"] = 15;
  st.onStatus(cam, kT0);
  msg::NodeStatus trk;
  trk.set_node_id("tracker-cam1");
  trk.set_role("tracker");
  trk.set_state(msg::DEGRADED);
  trk.set_host("host \"a\"\\b");  // a label value that needs escaping
  auto* sub = trk.add_topics();
  sub->set_topic("panoptes/frames");
  sub->set_direction("sub");
  sub->set_count(440);
  sub->set_drops(3);
  (*trk.mutable_metrics())["dropped_frames"] = 7;
  (*trk.mutable_metrics())["lost_frames"] = 3;
  st.onStatus(trk, kT0);
  msg::NodeStatus alarm;
  alarm.set_node_id("alarm");
  alarm.set_role("alarm");
  alarm.set_state(msg::RUNNING);
  (*alarm.mutable_metrics())["sink.log.sent"] = 4;
  (*alarm.mutable_metrics())["sink.hook.failed"] = 2;
  st.onStatus(alarm, kT0);
  msg::NodeStatus fusion;
  fusion.set_node_id("fusion");
  fusion.set_role("fusion");
  fusion.set_state(msg::RUNNING);
  (*fusion.mutable_metrics())["step_p50_ms"] = 1.5;
  (*fusion.mutable_metrics())["step_p99_ms"] = 4;
  st.onStatus(fusion, kT0);
  for (int i = 1; i <= 10; ++i) {
    const Nanos t = kT0 + i * kS / 15;
    st.onFrame("cam1", static_cast<std::uint64_t>(i), t, 640, 480, t);
    msg::Tracks2D tr;
    tr.set_camera_id("cam1");
    tr.set_processing_ns(i * 3 * kNsPerMs);  // 3 .. 30 ms
    st.onTracks(tr, t);
  }
  msg::Alarm a;
  a.set_alarm_id("a1");
  a.set_rule_id("r_gate");
  a.set_severity(msg::WARNING);
  a.set_state(msg::RAISED);
  st.onAlarm(a, kT0);
  msg::Targets3D step;
  step.set_time_ns(kT0);
  step.add_targets()->set_state(msg::TARGET_CONFIRMED);
  step.add_targets()->set_state(msg::TARGET_TENTATIVE);
  st.onTargets(step, kT0);
  return st;
}

TEST(ConsoleMetrics, FollowThePrometheusTextFormatAndNamingRules) {
  const SiteState st = fedState();
  ConsoleCounters c;
  c.jpegs_sent["cam1"] = 5;
  const std::string text = renderMetrics(st, c, kT0 + kS);
  std::map<std::string, std::string> types;
  const auto samples = parse(text, &types);
  ASSERT_GT(samples.size(), 40u);
  static const std::regex snake("^panoptes_[a-z0-9_]+$");
  for (const auto& [name, type] : types) {
    EXPECT_TRUE(std::regex_match(name, snake)) << name;
    EXPECT_EQ(type == "counter", name.ends_with("_total")) << name << " is a " << type;
    EXPECT_TRUE(type == "counter" || type == "gauge" || type == "histogram") << name;
    for (const char* unit : {"_ms", "_milliseconds", "_percent", "_mb", "_kb"})
      EXPECT_EQ(name.find(unit), std::string::npos) << name << ": not a base unit";
  }
  for (const char* required :
       {"panoptes_camera_up", "panoptes_camera_frames_received_total", "panoptes_camera_frames_dropped_total",
        "panoptes_camera_frames_lost_total", "panoptes_camera_last_frame_timestamp_seconds",
        "panoptes_camera_frame_processing_duration_seconds", "panoptes_node_cpu_usage_ratio",
        "panoptes_node_resident_memory_bytes", "panoptes_node_state", "panoptes_fusion_step_duration_seconds",
        "panoptes_fusion_targets", "panoptes_alarms_raised_total", "panoptes_sink_deliveries_total",
        "panoptes_sink_failures_total"})
    EXPECT_TRUE(types.count(required)) << required;
}

TEST(ConsoleMetrics, CarryTheFiguresOfTheNodesAndTheCameras) {
  const SiteState st = fedState();
  const std::string text = renderMetrics(st, ConsoleCounters{}, kT0 + kS);
  std::map<std::string, std::string> types;
  const auto s = parse(text, &types);
  EXPECT_EQ(value(s, "panoptes_camera_up", R"({camera="cam1"})"), 1);
  EXPECT_EQ(value(s, "panoptes_camera_up", R"({camera="cam2"})"), 0);  // no frame yet: waiting, not up
  EXPECT_EQ(value(s, "panoptes_camera_frames_published_total", R"({camera="cam1"})"), 450);
  EXPECT_EQ(value(s, "panoptes_camera_frames_received_total", R"({camera="cam1"})"), 440);
  EXPECT_EQ(value(s, "panoptes_camera_frames_dropped_total", R"({camera="cam1"})"), 7);
  EXPECT_EQ(value(s, "panoptes_camera_frames_lost_total", R"({camera="cam1"})"), 3);
  EXPECT_NEAR(value(s, "panoptes_camera_last_frame_timestamp_seconds", R"({camera="cam1"})"), toSeconds(kT0) + 10.0 / 15, 1e-3);
  // Processing 3, 6, ..., 30 ms: 1 at or under 5 ms, 3 under 10 ms, all under 50 ms.
  EXPECT_EQ(value(s, "panoptes_camera_frame_processing_duration_seconds_bucket", R"({camera="cam1",le="0.005"})"), 1);
  EXPECT_EQ(value(s, "panoptes_camera_frame_processing_duration_seconds_bucket", R"({camera="cam1",le="0.01"})"), 3);
  EXPECT_EQ(value(s, "panoptes_camera_frame_processing_duration_seconds_bucket", R"({camera="cam1",le="0.05"})"), 10);
  EXPECT_EQ(value(s, "panoptes_camera_frame_processing_duration_seconds_bucket", R"({camera="cam1",le="+Inf"})"), 10);
  EXPECT_EQ(value(s, "panoptes_camera_frame_processing_duration_seconds_count", R"({camera="cam1"})"), 10);
  EXPECT_NEAR(value(s, "panoptes_camera_frame_processing_duration_seconds_sum", R"({camera="cam1"})"), 0.165, 1e-9);
  EXPECT_EQ(value(s, "panoptes_node_cpu_usage_ratio", R"({node="camera-cam1"})"), 0.125);
  EXPECT_EQ(value(s, "panoptes_node_resident_memory_bytes", R"({node="camera-cam1"})"), 50'000'000);
  EXPECT_EQ(value(s, "panoptes_node_state", R"({node="tracker-cam1",state="degraded"})"), 1);
  EXPECT_EQ(value(s, "panoptes_node_state", R"({node="tracker-cam1",state="running"})"), 0);
  EXPECT_EQ(value(s, "panoptes_topic_dropped_total", R"({node="tracker-cam1",topic="panoptes/frames",direction="sub"})"), 3);
  EXPECT_NE(text.find(R"(host="host \"a\"\\b")"), std::string::npos);
  EXPECT_EQ(value(s, "panoptes_fusion_step_duration_seconds", R"({node="fusion",percentile="99"})"), 0.004);
  EXPECT_EQ(value(s, "panoptes_fusion_targets", ""), 1);  // the tentative one is not counted
  EXPECT_EQ(value(s, "panoptes_alarms_raised_total", R"({rule="r_gate",severity="warning"})"), 1);
  EXPECT_EQ(value(s, "panoptes_alarms_active", R"({rule="r_gate",severity="warning"})"), 1);
  EXPECT_EQ(value(s, "panoptes_sink_deliveries_total", R"({node="alarm",sink="log"})"), 4);
  EXPECT_EQ(value(s, "panoptes_sink_failures_total", R"({node="alarm",sink="hook"})"), 2);
}

TEST(ConsoleMetrics, ACameraDownShowsAsZero) {
  const SiteState st = fedState();
  std::map<std::string, std::string> types;
  const auto s = parse(renderMetrics(st, ConsoleCounters{}, kT0 + 10 * kS), &types);
  EXPECT_EQ(value(s, "panoptes_camera_up", R"({camera="cam1"})"), 0);
  EXPECT_EQ(value(s, "panoptes_node_up", R"({node="camera-cam1"})"), 0);
}

TEST(ConsoleMetrics, LabelValuesAreEscaped) {
  EXPECT_EQ(escapeLabel("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
}

}  // namespace
}  // namespace panoptes::console
