#include "panoptes/console/metrics.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

namespace panoptes::console {

namespace {

std::string num(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  // The shortest form that reads back as the same double (0.05, not 0.050000000000000003).
  char buf[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

using Labels = std::vector<std::pair<std::string, std::string>>;

class Writer {
 public:
  // Starts a family; every family has HELP and TYPE.
  void family(const std::string& name, const std::string& type, const std::string& help) {
    out_ << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n";
  }
  void sample(const std::string& name, const Labels& labels, double value) {
    out_ << name;
    if (!labels.empty()) {
      out_ << "{";
      for (std::size_t i = 0; i < labels.size(); ++i)
        out_ << (i ? "," : "") << labels[i].first << "=\"" << escapeLabel(labels[i].second) << "\"";
      out_ << "}";
    }
    out_ << " " << num(value) << "\n";
  }
  void histogram(const std::string& name, const Labels& labels, const Histogram& h) {
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < h.counts().size(); ++i) {
      cumulative += h.counts()[i];
      Labels l = labels;
      l.emplace_back("le", i < h.bounds().size() ? num(h.bounds()[i]) : "+Inf");
      sample(name + "_bucket", l, static_cast<double>(cumulative));
    }
    sample(name + "_sum", labels, h.sum());
    sample(name + "_count", labels, static_cast<double>(h.count()));
  }
  std::string str() const { return out_.str(); }

 private:
  std::ostringstream out_;
};

double metric(const msg::NodeStatus& s, const std::string& key, double fallback = 0) {
  const auto it = s.metrics().find(key);
  return it != s.metrics().end() ? it->second : fallback;
}

const msg::TopicCounters* topic(const msg::NodeStatus& s, const std::string& name, const std::string& direction) {
  for (const auto& t : s.topics())
    if (t.topic() == name && t.direction() == direction) return &t;
  return nullptr;
}

const char* stateName(msg::NodeState s) {
  switch (s) {
    case msg::STARTING: return "starting";
    case msg::RUNNING: return "running";
    case msg::DEGRADED: return "degraded";
    case msg::OFFLINE: return "offline";
    case msg::STOPPING: return "stopping";
    default: return "unspecified";
  }
}

}  // namespace

std::string escapeLabel(const std::string& value) {
  std::string out;
  out.reserve(value.size());
  for (const char c : value) {
    if (c == '\\') out += "\\\\";
    else if (c == '"') out += "\\\"";
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}

std::string renderMetrics(const SiteState& state, const ConsoleCounters& console, Nanos now) {
  Writer w;
  const Health health = state.health(now);
  const auto& statuses = state.statuses();
  auto status = [&](const std::string& id) -> const msg::NodeStatus* {
    const auto it = statuses.find(id);
    return it != statuses.end() ? &it->second : nullptr;
  };

  // ---- cameras
  w.family("panoptes_camera_up", "gauge", "1 while the camera delivers changing frames within its timeout, else 0.");
  for (const auto& c : health.cameras()) w.sample("panoptes_camera_up", {{"camera", c.id()}}, c.health() == CAMERA_UP ? 1 : 0);
  w.family("panoptes_camera_frozen", "gauge", "1 while the camera sends the same picture for longer than its timeout.");
  for (const auto& c : health.cameras())
    w.sample("panoptes_camera_frozen", {{"camera", c.id()}}, c.health() == CAMERA_FROZEN ? 1 : 0);
  w.family("panoptes_camera_timeout_seconds", "gauge", "Silence or sameness after which the camera counts as down or frozen.");
  for (const auto& c : health.cameras()) w.sample("panoptes_camera_timeout_seconds", {{"camera", c.id()}}, c.timeout_s());
  w.family("panoptes_camera_last_frame_timestamp_seconds", "gauge",
           "Capture time of the camera's latest frame seen by the console, seconds since the epoch.");
  for (const auto& c : health.cameras())
    if (c.last_frame_ns() > 0)
      w.sample("panoptes_camera_last_frame_timestamp_seconds", {{"camera", c.id()}}, toSeconds(c.last_frame_ns()));

  struct CameraCounter {
    const char* name;
    const char* help;
    const char* node_prefix;
    std::function<std::optional<double>(const msg::NodeStatus&)> value;
  };
  const std::vector<CameraCounter> counters = {
      {"panoptes_camera_frames_published_total", "Frames the camera node published.", "camera-",
       [](const msg::NodeStatus& s) -> std::optional<double> {
         if (s.metrics().count("frames")) return metric(s, "frames");
         return std::nullopt;
       }},
      {"panoptes_camera_frames_received_total", "Frames of the camera its tracker received from the bus.", "tracker-",
       [](const msg::NodeStatus& s) -> std::optional<double> {
         if (const auto* t = topic(s, "panoptes/frames", "sub")) return static_cast<double>(t->count());
         return std::nullopt;
       }},
      {"panoptes_camera_frames_dropped_total", "Frames of the camera its tracker dropped (queue full, it fell behind).",
       "tracker-",
       [](const msg::NodeStatus& s) -> std::optional<double> {
         if (s.metrics().count("dropped_frames")) return metric(s, "dropped_frames");
         return std::nullopt;
       }},
      {"panoptes_camera_frames_lost_total", "Frames of the camera lost on the bus (sequence gaps at its tracker).",
       "tracker-",
       [](const msg::NodeStatus& s) -> std::optional<double> {
         if (s.metrics().count("lost_frames")) return metric(s, "lost_frames");
         return std::nullopt;
       }},
  };
  for (const auto& k : counters) {
    w.family(k.name, "counter", k.help);
    for (const auto& c : health.cameras()) {
      const auto* s = status(k.node_prefix + c.id());
      if (!s) continue;
      if (const auto v = k.value(*s)) w.sample(k.name, {{"camera", c.id()}}, *v);
    }
  }
  w.family("panoptes_camera_frame_processing_duration_seconds", "histogram",
           "Time the camera's tracker spent on one frame (Tracks2D.processing_ns).");
  for (const auto& c : health.cameras()) {
    const auto f = state.cameraFigures(c.id());
    if (f.processing) w.histogram("panoptes_camera_frame_processing_duration_seconds", {{"camera", c.id()}}, *f.processing);
  }
  w.family("panoptes_camera_tracks", "gauge", "Confirmed 2-D tracks in the camera's latest Tracks2D.");
  for (const auto& c : health.cameras()) w.sample("panoptes_camera_tracks", {{"camera", c.id()}}, c.tracks());

  // ---- nodes
  w.family("panoptes_node_up", "gauge", "1 while the node reports status (within 3 periods, not stopping).");
  for (const auto& n : health.nodes()) w.sample("panoptes_node_up", {{"node", n.status().node_id()}}, n.up() ? 1 : 0);
  w.family("panoptes_node_state", "gauge", "The node's reported state: 1 for the current one.");
  for (const auto& n : health.nodes())
    for (const auto st : {msg::STARTING, msg::RUNNING, msg::DEGRADED, msg::OFFLINE, msg::STOPPING})
      w.sample("panoptes_node_state", {{"node", n.status().node_id()}, {"state", stateName(st)}},
               n.status().state() == st ? 1 : 0);
  w.family("panoptes_node_info", "gauge", "Who the node is: role, host, DDS vendor, version (always 1).");
  for (const auto& n : health.nodes()) {
    const auto& s = n.status();
    w.sample("panoptes_node_info",
             {{"node", s.node_id()}, {"role", s.role()}, {"host", s.host()}, {"vendor", s.dds_vendor()}, {"version", s.version()}},
             1);
  }
  w.family("panoptes_node_cpu_usage_ratio", "gauge", "Process CPU over the last status period, fraction of one core.");
  for (const auto& n : health.nodes())
    w.sample("panoptes_node_cpu_usage_ratio", {{"node", n.status().node_id()}}, n.status().cpu_percent() / 100.0);
  w.family("panoptes_node_resident_memory_bytes", "gauge", "Resident memory of the node's process.");
  for (const auto& n : health.nodes())
    w.sample("panoptes_node_resident_memory_bytes", {{"node", n.status().node_id()}}, static_cast<double>(n.status().rss_bytes()));
  w.family("panoptes_node_start_time_seconds", "gauge", "When the node started, seconds since the epoch.");
  for (const auto& n : health.nodes())
    w.sample("panoptes_node_start_time_seconds", {{"node", n.status().node_id()}}, toSeconds(n.status().started_ns()));
  w.family("panoptes_node_latency_seconds", "gauge",
           "Capture-to-output latency over the last status period, by percentile (50, 99).");
  for (const auto& n : health.nodes()) {
    const auto& s = n.status();
    if (s.latency_p50_ms() <= 0 && s.latency_p99_ms() <= 0) continue;
    w.sample("panoptes_node_latency_seconds", {{"node", s.node_id()}, {"percentile", "50"}}, s.latency_p50_ms() / 1e3);
    w.sample("panoptes_node_latency_seconds", {{"node", s.node_id()}, {"percentile", "99"}}, s.latency_p99_ms() / 1e3);
  }
  w.family("panoptes_node_status_age_seconds", "gauge", "Time since the node's latest status reached the console.");
  for (const auto& n : health.nodes()) w.sample("panoptes_node_status_age_seconds", {{"node", n.status().node_id()}}, n.age_s());
  w.family("panoptes_topic_messages_total", "counter", "Samples the node published or received on a topic.");
  for (const auto& n : health.nodes())
    for (const auto& t : n.status().topics())
      w.sample("panoptes_topic_messages_total", {{"node", n.status().node_id()}, {"topic", t.topic()}, {"direction", t.direction()}},
               static_cast<double>(t.count()));
  w.family("panoptes_topic_dropped_total", "counter", "Samples the node lost on a topic (sequence gaps, overflows).");
  for (const auto& n : health.nodes())
    for (const auto& t : n.status().topics())
      w.sample("panoptes_topic_dropped_total", {{"node", n.status().node_id()}, {"topic", t.topic()}, {"direction", t.direction()}},
               static_cast<double>(t.drops()));
  w.family("panoptes_topic_malformed_total", "counter", "Samples the node refused on a topic (did not parse or lied).");
  for (const auto& n : health.nodes())
    for (const auto& t : n.status().topics())
      w.sample("panoptes_topic_malformed_total", {{"node", n.status().node_id()}, {"topic", t.topic()}, {"direction", t.direction()}},
               static_cast<double>(t.malformed()));
  w.family("panoptes_ready", "gauge", "1 when every expected node reports status (as /readyz).");
  w.sample("panoptes_ready", {}, health.ready() ? 1 : 0);

  // ---- fusion
  w.family("panoptes_fusion_step_duration_seconds", "gauge", "Fusion's time per step over its last status period, by percentile (50, 99).");
  for (const auto& [id, s] : statuses) {
    if (s.role() != "fusion") continue;
    w.sample("panoptes_fusion_step_duration_seconds", {{"node", id}, {"percentile", "50"}}, metric(s, "step_p50_ms") / 1e3);
    w.sample("panoptes_fusion_step_duration_seconds", {{"node", id}, {"percentile", "99"}}, metric(s, "step_p99_ms") / 1e3);
  }
  w.family("panoptes_fusion_targets", "gauge", "Confirmed and coasting 3-D targets in the latest fusion step.");
  w.sample("panoptes_fusion_targets", {}, static_cast<double>(state.lastStepTargets()));
  w.family("panoptes_fusion_steps_total", "counter", "Fusion steps (Targets3D) the console received.");
  w.sample("panoptes_fusion_steps_total", {}, static_cast<double>(state.steps()));

  // ---- alarms
  const auto counts = state.alarmCounts();
  w.family("panoptes_alarms_raised_total", "counter", "Alarms raised, by rule and severity, as the console saw them.");
  for (const auto& [key, c] : counts)
    w.sample("panoptes_alarms_raised_total", {{"rule", key.first}, {"severity", key.second}}, static_cast<double>(c.raised));
  w.family("panoptes_alarms_active", "gauge", "Alarms raised and not cleared, by rule and severity.");
  for (const auto& [key, c] : counts)
    w.sample("panoptes_alarms_active", {{"rule", key.first}, {"severity", key.second}}, static_cast<double>(c.active));
  w.family("panoptes_alarm_acks_total", "counter", "Operators' acknowledgements and comments, by kind.");
  for (const auto& [kind, n] : state.ackCounts()) w.sample("panoptes_alarm_acks_total", {{"kind", kind}}, static_cast<double>(n));

  // ---- sinks (the alarm node's figures: metrics "sink.ID.sent|failed|dropped")
  struct SinkFigures {
    double sent = 0, failed = 0, dropped = 0;
  };
  std::map<std::pair<std::string, std::string>, SinkFigures> sinks;  // (node, sink)
  for (const auto& [id, s] : statuses) {
    for (const auto& [key, v] : s.metrics()) {
      if (key.rfind("sink.", 0) != 0) continue;
      const auto dot = key.rfind('.');
      if (dot <= 5) continue;
      const std::string sink = key.substr(5, dot - 5), what = key.substr(dot + 1);
      auto& f = sinks[{id, sink}];
      if (what == "sent") f.sent = v;
      else if (what == "failed") f.failed = v;
      else if (what == "dropped") f.dropped = v;
    }
  }
  w.family("panoptes_sink_deliveries_total", "counter", "Alarms an alarm sink delivered.");
  for (const auto& [k, f] : sinks) w.sample("panoptes_sink_deliveries_total", {{"node", k.first}, {"sink", k.second}}, f.sent);
  w.family("panoptes_sink_failures_total", "counter", "Alarms an alarm sink failed to deliver.");
  for (const auto& [k, f] : sinks) w.sample("panoptes_sink_failures_total", {{"node", k.first}, {"sink", k.second}}, f.failed);
  w.family("panoptes_sink_dropped_total", "counter", "Alarms an alarm sink dropped (its queue was full).");
  for (const auto& [k, f] : sinks) w.sample("panoptes_sink_dropped_total", {{"node", k.first}, {"sink", k.second}}, f.dropped);

  // ---- the console itself
  w.family("panoptes_console_jpegs_sent_total", "counter", "Camera pictures the console sent to viewers.");
  for (const auto& [cam, n] : console.jpegs_sent) w.sample("panoptes_console_jpegs_sent_total", {{"camera", cam}}, static_cast<double>(n));
  w.family("panoptes_console_event_streams", "gauge", "Event streams (open pages) now.");
  w.sample("panoptes_console_event_streams", {}, static_cast<double>(console.event_streams));
  w.family("panoptes_console_logins_total", "counter", "Login attempts, by result.");
  w.sample("panoptes_console_logins_total", {{"result", "ok"}}, static_cast<double>(console.logins_ok));
  w.sample("panoptes_console_logins_total", {{"result", "failed"}}, static_cast<double>(console.logins_failed));
  w.family("panoptes_console_requests_refused_total", "counter", "Requests refused for want of a login or token.");
  w.sample("panoptes_console_requests_refused_total", {}, static_cast<double>(console.requests_refused));
  w.family("panoptes_console_frames_received_total", "counter", "Camera frames the console itself received.");
  w.sample("panoptes_console_frames_received_total", {}, static_cast<double>(console.frames_received));
  return w.str();
}

}  // namespace panoptes::console
