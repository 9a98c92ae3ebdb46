#pragma once
// What the alarm node takes from the bus before the engine sees it, and what
// it refuses (docs/security.md, "What the nodes refuse"). No DDS, no clock:
// the node passes the time it received each message (`now_ns`, this host's
// wall clock) and converts the messages into the plain structs below.
//
//   StepGate gate(site.max_clock_ahead_s());
//   if (std::string why = gate.admit(targets.time_ns(), wallNs()); !why.empty()) refuse(why);
//   else engine.step(..., targets.time_ns(), ...);
//
//   CameraReports cameras(site, site.max_clock_ahead_s(), 3 * site.status_period_s());
//   std::string why;
//   cameras.take(status, wallNs(), &why);   // camera health: cameras.seen()
//
// Every refusal is counted under a reason (refusals(): reason -> count),
// which the node publishes in its status as `refused.<reason>`.
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "panoptes/common/writer_hold.hpp"
#include "panoptes/alarm/types.hpp"
#include "panoptes/config/site.pb.h"

namespace panoptes::alarm {

// Reason -> how many were refused for it.
using Refusals = std::map<std::string, std::uint64_t>;

// All refusals, whatever their reason.
inline std::uint64_t total(const Refusals& r) {
  std::uint64_t n = 0;
  for (const auto& [reason, k] : r) n += k;
  return n;
}

// The step clock, from the times of the Targets3D. A step time more than
// `max_clock_ahead_s` ahead of the receiving clock is refused
// ("targets3d_ahead"): taken, it would become the last step and every
// genuine, older step after it would be refused as going backwards. A step
// time before the last step is refused ("targets3d_behind"): the engine's
// time only goes forward. A refused time changes nothing.
class StepGate {
 public:
  explicit StepGate(double max_clock_ahead_s) : max_ahead_s_(max_clock_ahead_s) {}
  // "" when a step at `time_ns`, received at `now_ns`, may run (it is then
  // the last step); else why not.
  std::string admit(std::int64_t time_ns, std::int64_t now_ns);
  std::int64_t lastStep() const { return last_ns_; }  // 0: none yet
  const Refusals& refusals() const { return refusals_; }

 private:
  double max_ahead_s_;
  std::int64_t last_ns_ = 0;
  Refusals refusals_;
};

// A NodeStatus as far as camera health cares (the node converts it).
struct CameraStatus {
  std::string key;             // the sample's key (a status's key is its node id)
  std::uint64_t writer = 0;    // the DDS writer that sent it (a number per writer; 0: unknown)
  std::string node_id;
  std::string role;            // "camera" for camera nodes
  std::string camera_id;
  bool running = false;        // state RUNNING
  bool stopping = false;       // state STOPPING: its last status
  std::optional<double> fps;     // metrics "fps"
  std::optional<double> frames;  // metrics "frames"
  std::int64_t time_ns = 0;    // when the status was made (its host's wall clock)
};

// When each of the site's cameras was last seen, from its camera node's
// status: seen while the node says RUNNING and delivers frames (a status that
// goes on with fps 0 after frames came is a camera whose frames stopped; one
// that has sent none yet waits for its source's start). Only statuses of
// role "camera" speak for a camera; the others are ignored (not refused).
// Refused, counted, and changing nothing:
//  status_key      the key is not the status's node id;
//  status_camera   the camera is not one of the site's (a site that names no
//                  camera knows none): an invented camera id is neither
//                  watched nor remembered, so it raises nothing;
//  status_ahead    made more than max_clock_ahead_s ahead of the receiving
//                  clock: taken, it would keep its camera "seen" until then;
//  status_writer   the camera is held by another writer (below).
// Writers (WriterHold): the first writer (CameraStatus::writer) that reports a camera
// holds it; another writer's statuses for that camera are refused until the
// holder has said STOPPING or been silent for `hold_s` (received clock).
// So a second publisher cannot speak for a camera whose own node is alive
// (its frames stopped: fps 0); a restarted camera node (a new writer) is
// taken at once after a clean stop, after hold_s after a crash. A writer
// 0 (unknown) holds nothing and is taken as any other.
class CameraReports {
 public:
  CameraReports(const config::Site& site, double max_clock_ahead_s, double hold_s);
  // Takes one status received at `now_ns`. True when it says its camera was
  // seen (seen() then has it); `why` (may be null) gets the reason when it
  // is refused, "" otherwise.
  bool take(const CameraStatus& status, std::int64_t now_ns, std::string* why);
  // Every camera seen so far and when (its latest status's time).
  std::vector<CameraSeen> seen() const;
  const Refusals& refusals() const { return refusals_; }

 private:
  std::string refuse(const char* reason, std::string why);
  std::set<std::string> cameras_;
  double max_ahead_s_;
  std::map<std::string, std::int64_t> seen_;
  WriterHold holders_;  // per camera
  Refusals refusals_;
};

}  // namespace panoptes::alarm
