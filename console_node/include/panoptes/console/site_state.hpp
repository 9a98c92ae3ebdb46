#pragma once
// The console's core (docs/console.md): what it knows of the site, fed from
// the bus by the node adapter and read by the HTTP handlers. No DDS, no
// clock: every call that depends on time is given `now` (wall clock, ns).
// Not thread-safe: the adapter holds one lock around it.
//
//   SiteState state(site, settingsFrom(site), site_dir);
//   state.onStatus(status, now);    state.onTargets(targets, now);
//   state.onAlarm(alarm, now);      state.onAck(ack, now);
//   state.onTracks(tracks, now);     // the camera delivers; its same_picture_frames
//   state.onFrame(camera, seq, capture_ns, w, h, now);  // a watched camera's frame
//   state.health(now).cameras[0].health() == CAMERA_FROZEN  // same picture for its timeout

#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "panoptes/alarm.pb.h"
#include "panoptes/config/site.pb.h"
#include "panoptes/console.pb.h"
#include "panoptes/console/settings.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"
#include "panoptes/tracks2d.pb.h"

namespace panoptes::console {

// The still map: area, zones, tripwires, cameras with their ground field of
// view (from each camera's calibration; a camera without one is listed
// without a field of view). Problems (a calibration the camera model
// refuses) go to `problems`.
SiteMap siteMap(const config::Site& site, const std::filesystem::path& site_dir,
                std::vector<std::string>* problems = nullptr);

// Fixed-bucket histogram in seconds, as Prometheus counts one.
class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds_s);
  void observe(double seconds);
  const std::vector<double>& bounds() const { return bounds_; }
  const std::vector<std::uint64_t>& counts() const { return counts_; }  // per bucket, not cumulative; last: +Inf
  double sum() const { return sum_; }
  std::uint64_t count() const { return count_; }

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;
  double sum_ = 0;
  std::uint64_t count_ = 0;
};

// Buckets for per-frame processing: 1 ms .. 1 s.
std::vector<double> processingBuckets();

class SiteState {
 public:
  SiteState(SiteMap map, Settings settings, Nanos started_ns);

  const SiteMap& map() const { return map_; }
  const Settings& settings() const { return settings_; }

  // ---- input (each returns whether what the page shows changed)
  // A status received under `key` (a status's key is its node id). Refused,
  // counted under its reason (refusals()) and kept nowhere: a key that is
  // not its node id ("status_key"), a camera id that is not one of the
  // site's ("status_camera"). Returns why it was refused, "" when taken.
  // At most kMaxNodes statuses are kept: beyond, the one heard longest ago
  // is forgotten (invented node ids cost no memory for ever).
  std::string onStatus(const msg::NodeStatus& status, std::string_view key, Nanos now);
  // The same for a status whose key is its node id.
  void onStatus(const msg::NodeStatus& status, Nanos now) { onStatus(status, status.node_id(), now); }
  static constexpr std::size_t kMaxNodes = 1024;
  const std::map<std::string, std::uint64_t>& refusals() const { return refusals_; }
  bool onTargets(const msg::Targets3D& targets, Nanos now);
  bool onAlarm(const msg::Alarm& alarm, Nanos now);
  // False when the ack is refused (see checkAck) or already known (same ack_id).
  bool onAck(const msg::AlarmAck& ack);
  void onFrame(const std::string& camera, std::uint64_t seq, Nanos capture_ns, std::uint32_t width,
               std::uint32_t height, Nanos now);
  void onTracks(const msg::Tracks2D& tracks, Nanos now);

  // ---- output
  MapTargets targets() const;
  AlarmList alarms() const;
  std::optional<AlarmView> alarm(const std::string& alarm_id) const;
  // The alarm's snapshot JPEG, empty when it has none.
  std::string snapshot(const std::string& alarm_id) const;
  Health health(Nanos now) const;
  bool ready(Nanos now, std::vector<std::string>* missing = nullptr) const;
  // Bumped whenever alarms() would return something else.
  std::uint64_t alarmsVersion() const { return alarms_version_; }
  std::uint64_t targetsVersion() const { return targets_version_; }

  // ---- figures for /metrics
  struct CameraFigures {
    const Histogram* processing = nullptr;   // tracker time per frame (Tracks2D.processing_ns)
    Nanos last_frame_capture_ns = 0;
  };
  CameraFigures cameraFigures(const std::string& camera) const;
  struct AlarmCount {
    std::uint64_t raised = 0;
    std::uint64_t active = 0;
  };
  // By (rule id, severity name).
  std::map<std::pair<std::string, std::string>, AlarmCount> alarmCounts() const;
  std::map<std::string, std::uint64_t> ackCounts() const;  // by kind: "acknowledge", "comment"
  // Latest status of every node seen, and whether it is up at `now`.
  const std::map<std::string, msg::NodeStatus>& statuses() const { return statuses_; }
  bool nodeUp(const std::string& node_id, Nanos now) const;
  std::uint64_t steps() const { return steps_; }
  std::size_t lastStepTargets() const;

  // "" when an ack may be taken: it names an alarm id and an ack id, has a
  // known kind, a comment within kMaxCommentBytes, and a user.
  static std::string checkAck(const msg::AlarmAck& ack);
  static constexpr std::size_t kMaxCommentBytes = 1000;

 private:
  struct Camera {
    // From the tracker's Tracks2D.same_picture_frames: receipt of the first
    // Tracks2D of the picture its latest ones repeat (or of the first one
    // this console got), and the frames showing it.
    Nanos same_since = 0;
    std::uint64_t same_frames = 0;
    Nanos last_frame_ns = 0;    // first receipt of the newest frame heard of (wall clock)
    Nanos last_capture_ns = 0;  // its capture time, from a Frame or a Tracks2D
    std::uint64_t seq = 0;
    std::uint32_t width = 0, height = 0;
    std::uint32_t tracks = 0;
    Histogram processing{processingBuckets()};
  };
  struct AlarmEntry {
    AlarmView view;
    std::string snapshot;
    std::uint64_t order = 0;    // arrival of its first message
  };
  struct PathPoint {
    Nanos t;
    double x, y;
  };

  CameraView cameraView(const std::string& id, Nanos now) const;
  static void heardOf(Camera& c, Nanos capture_ns, Nanos now);
  void attachAck(AlarmEntry& e, const msg::AlarmAck& ack);
  void trimRecent();

  SiteMap map_;
  Settings settings_;
  Nanos started_ns_;
  std::map<std::string, msg::NodeStatus> statuses_;
  std::map<std::string, Nanos> status_seen_;   // node id -> receipt (wall clock)
  std::map<std::string, std::uint64_t> refusals_;  // reason -> statuses refused
  std::map<std::string, Camera> cameras_;
  msg::Targets3D last_targets_;
  Nanos last_targets_ns_ = 0;
  std::map<std::uint64_t, std::deque<PathPoint>> paths_;
  std::map<std::string, AlarmEntry> alarms_;
  std::map<std::pair<std::string, std::string>, AlarmCount> alarm_counts_;
  std::set<std::string> ack_ids_;
  std::map<std::string, std::vector<msg::AlarmAck>> pending_acks_;  // for alarms not seen yet
  std::map<std::string, std::uint64_t> ack_counts_;
  std::uint64_t alarm_order_ = 0;
  std::uint64_t alarms_version_ = 0;
  std::uint64_t targets_version_ = 0;
  std::uint64_t steps_ = 0;
};

std::string severityName(msg::Severity s);  // "info", "warning", "critical", "unspecified"

}  // namespace panoptes::console
