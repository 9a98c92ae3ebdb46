#pragma once
// alarm_node's adapter: Targets3D in, rules evaluated by the alarm core,
// alarms out on the alarms topic and to every configured sink. Camera
// health comes from the status topic (camera nodes' own reports). The
// conversions between bus messages and the core's types: messages.hpp.
//
// The step (engine) runs on the Targets3D callback and hands each step's
// alarms to one output thread, in order, which attaches snapshots (rules with
// `snapshot: true`: a JPEG of the target cut from the latest frame of a camera
// that saw it), publishes them on the bus and gives them to the sinks. The
// frames of the site's calibrated cameras are subscribed only when a rule
// wants snapshots; the latest one per camera is kept, encoded (no decode on
// the frame path or in the step). A snapshot travels once, in the RAISED.
//
// Restart: the output thread keeps what it announced as active (the latest
// message of each alarm not yet CLEARED) in the state file
// <data_dir>/alarm_state/[<partition>-]<node id>.state (state_file.hpp),
// written ahead of each batch (with the batch as `unsent`) and again once it
// is sent; with nothing active the file is removed. At start the file
// is read and the engine reconciles those alarms (engine.hpp, Restart); a
// batch left unsent by a crash is sent again first. A CLEARED alarm's
// instance is disposed on the bus once the clear is acknowledged (or 5 s
// later at most), so the alarms topic holds only active alarms.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <thread>
#include <mutex>

#include "node/messages.hpp"
#include "panoptes/alarm/engine.hpp"
#include "panoptes/alarm/intake.hpp"
#include "panoptes/alarm/sinks.hpp"
#include "panoptes/alarm/snapshot.hpp"
#include "panoptes/alarm/state_file.hpp"
#include "panoptes/common/frame_gate.hpp"
#include "panoptes/common/node.hpp"
#include "panoptes/common/time.hpp"
#include "panoptes/frame.pb.h"
#include "panoptes/status.pb.h"
#include "panoptes/targets3d.pb.h"

namespace panoptes::alarm_node {

void addFlags(Flags& flags);

class AlarmNode final : public Node {
 public:
  explicit AlarmNode(NodeContext& ctx);
  ~AlarmNode() override;
  void start() override;
  void stop() override;
  void fillStatus(msg::NodeStatus& status) override;

 private:
  void onTargets(bus::Sample<msg::Targets3D>&& s);
  void onStatus(bus::Sample<msg::NodeStatus>&& s);
  void runTicker();
  alarm::StepContext context(std::int64_t time_ns);
  void emit(std::vector<msg::Alarm> alarms, std::int64_t stamp_ns);
  void runOutput();
  // Output thread: the state file with `announced_` and `unsent`.
  void saveState(const std::vector<msg::Alarm>& unsent);
  // Output thread: disposes the instances of cleared alarms once their
  // clear is acknowledged (at the latest kDisposeAfterS after it).
  void disposeCleared(bool stopping);

  // One step's alarms on their way out; `wants[i]`: what to cut for alarms[i].
  struct Batch {
    std::vector<msg::Alarm> alarms;
    std::vector<std::optional<alarm::SnapshotTarget>> wants;
    std::int64_t stamp_ns = 0;
  };
  static constexpr std::size_t kSnapshotBacklog = 32;  // batches queued: beyond, no snapshots
  static constexpr double kDisposeAfterS = 5.0;         // a reader that has not acknowledged a clear by then

  NodeContext& ctx_;
  std::unique_ptr<alarm::Engine> engine_;
  std::unique_ptr<alarm::SinkSet> sinks_;
  bus::Publisher<msg::Alarm> alarms_pub_;
  std::mutex engine_mutex_;  // the engine: steps and ticks come from two threads
  // Under engine_mutex_: the step clock (the last Targets3D's time). A
  // Targets3D more than the site's max_clock_ahead_s ahead of this host's
  // clock, or older than the last step, is refused (intake.hpp), counted as
  // malformed and by reason ("refused.targets3d_ahead", "..._behind").
  alarm::StepGate steps_;
  std::int64_t last_step_wall_ns_ = 0;  // wall clock when it came
  std::thread ticker_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  // Under mutex_: camera health's input, from camera nodes' statuses; a
  // status that lies about its key, names no camera of the site, is stamped
  // ahead or comes from another writer than the camera's is refused and
  // counted (intake.hpp, "refused.status_*").
  alarm::CameraReports camera_reports_;
  std::map<std::uint64_t, double> heights_;           // global id -> height_m of the last step
  std::set<std::string> snapshot_rules_;              // rule ids with snapshot: true
  std::unique_ptr<alarm::SnapshotCutter> cutter_;
  std::unique_ptr<alarm::FrameStore> frames_;
  std::uint64_t snapshots_ = 0, snapshots_missing_ = 0, snapshots_skipped_ = 0;
  // Output thread only: what was announced as active (alarm id -> latest
  // message, no snapshot), and cleared alarms whose instance is still on
  // the bus (id, steady time of the clear).
  std::filesystem::path state_path_;
  std::map<std::string, msg::Alarm> announced_;
  std::deque<std::pair<std::string, std::int64_t>> to_dispose_;
  // Under mutex_: state file writes that failed (the last reason), alarms
  // restored at start, instances disposed.
  std::uint64_t state_errors_ = 0, restored_ = 0, disposed_ = 0;
  std::string state_error_;
  std::mutex out_mutex_;
  std::condition_variable out_cv_;
  std::deque<Batch> out_queue_;
  bool out_stop_ = false;
  std::thread output_;
  Percentiles step_ms_{512};
  Percentiles latency_ms_{512};
  // Under mutex_: the write-ahead of the state file before a batch goes to
  // the bus (its fdatasync is on the capture -> alarm path).
  Percentiles write_ahead_ms_{512};
  RateMeter step_rate_{2.0};
  std::uint64_t raised_ = 0, cleared_ = 0;
  std::unique_ptr<bus::Subscriber<msg::NodeStatus>> status_sub_;
  std::shared_ptr<FrameGate> frame_gate_;  // its check's
  std::unique_ptr<bus::Subscriber<msg::Frame>> frames_sub_;
  std::unique_ptr<bus::Subscriber<msg::Targets3D>> targets_sub_;  // last: stopped first
};

}  // namespace panoptes::alarm_node
