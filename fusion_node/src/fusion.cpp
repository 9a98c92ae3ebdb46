#include "panoptes/fusion/fusion.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include "ground_kalman.hpp"
#include "panoptes/appearance/appearance.hpp"
#include "panoptes/common/assignment.hpp"
#include "panoptes/fusion/time_alignment.hpp"
#include "panoptes/fusion/triangulation.hpp"
#include "panoptes/common/time.hpp"

namespace panoptes::fusion {
namespace {

constexpr std::size_t kMaxCameras = 64;  // cameras of a target are a 64-bit mask
// A coasting target's gate grows with its predicted uncertainty: gate =
// sqrt(gate_ground^2 + (kGateSigmas * sigma)^2).
constexpr double kGateSigmas = 3.0;
// Height estimate: running mean over the first kHeightSamples, then an
// exponential average with that window.
constexpr double kHeightSamples = 15;
// A 2-D track already known to belong to a target keeps it within gates
// this many times wider: its tracker's identity is evidence of its own, and
// a target pulled off by one camera's bad box is brought back by the
// others' remembered views (measure drops the bad one).
constexpr double kRememberedWiden = 1.5;
// Appearance (panoptes/appearance/appearance.hpp distances, 0..1): the
// config's look_gate, look_cost and reidentify_distance (fusion.proto). A
// target's look blends about kLookWindow views.
constexpr float kLookWindow = 30;
// Re-identification: a new target takes a lost one's id within walking
// reach (metres per second since lost).
constexpr double kReachSpeed = 2.0;

// A standing person's identity taken by a passer-by (reclaimStolen): a
// confirmed target that stood within kStillRadius metres for kStillFor
// seconds and then moved off, while a new target was made where it stood
// within kStealWindow seconds of its leaving and has stood there since
// (within kStillRadius for kStandProof seconds). Two targets with standing
// places more than kStillRadius apart are two people (mergeDuplicates).
constexpr double kStillRadius = 0.5;
constexpr double kStillFor = 3.0;
constexpr double kStealWindow = 2.0;
constexpr double kStandProof = 1.0;

using CameraMask = std::uint64_t;

// One 2-D track of one camera, moved to the step time.
struct Observation {
  int camera = 0;
  std::uint64_t track_id = 0;
  cv::Point2d foot_px, head_px;  // distorted pixels
  cv::Point2d foot_n, head_n;    // normalized undistorted
  geometry::GroundHit ground;
  int target = -1;  // index into targets_ once assigned
  double cost = 0;  // association cost with that target
  double reprojection_px = 0;
  const Appearance* look = nullptr;  // its track's, in the camera's buffered frame (valid for the step)
};

struct Track3D {
  std::uint64_t id = 0;
  TargetState state = TargetState::kTentative;
  detail::GroundKalman filter;
  Nanos time_ns = 0;  // time the filter state is at
  Nanos first_seen_ns = 0;
  Nanos last_seen_ns = 0;
  int hits = 0;
  double height_m = 0;
  double height_samples = 0;
  // This step:
  cv::Point2d predicted;
  double gate_m = 0;
  CameraMask cameras = 0;
  std::vector<int> observations;
  double residual_px = 0;
  bool measured = false;
  int max_cameras = 0;  // most cameras that saw it in one step
  Appearance look;       // blended from its views' appearances (appearance.hpp)
  float look_weight = 0;
  bool ever_confirmed = false, just_confirmed = false, merged = false;
  cv::Vec2d z;      // measurement this step
  cv::Matx22d R;
  // Evidence of the cameras this step (weighEvidence): cameras whose clear
  // view of it holds one of its 2-D tracks, and cameras whose clear view
  // holds no box there at all.
  int seen = 0, contradicted = 0, clear = 0;  // clear: cameras with a clear view of it
  bool strong = false;  // seen once by as many cameras as confirmation asks
  Nanos weak_since = -1;  // first step of the current run of contradicted steps, -1: none
  // Standing (measured within kStillRadius of still_at since still_since,
  // -1: moving), and where it last stood long enough before moving off.
  Nanos still_since = -1;
  cv::Point2d still_at;  // where it stood when it stopped
  cv::Point2d still_sum;  // of its positions since
  int still_count = 0;
  Nanos left_ns = -1, left_still_since = -1;
  cv::Point2d left_from;
  bool reclaim_checked = false;  // reclaimStolen has looked at this stay

  cv::Point2d stillPlace() const { return still_sum / still_count; }
  // Confirmed (or coasting) and standing for kStillFor at `step_ns`.
  bool stoodLong(Nanos step_ns) const {
    return state != TargetState::kTentative && still_since >= 0 && toSeconds(step_ns - still_since) >= kStillFor;
  }
};

// A confirmed target that was deleted, for reidentify().
struct Lost {
  std::uint64_t id = 0;
  Nanos first_seen_ns = 0, lost_ns = 0;
  cv::Point2d position;
  Appearance look;
};

struct Memory {
  std::uint64_t global_id = 0;
  Nanos last_seen_ns = 0;
};


double distance(const cv::Point2d& a, const cv::Point2d& b) { return std::hypot(a.x - b.x, a.y - b.y); }

Expected<bool> checkConfig(const config::FusionConfig& c) {
  const auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (!positive(c.sync_window_s())) return Error{"fusion.sync_window_s must be > 0"};
  if (!positive(c.camera_timeout_s())) return Error{"fusion.camera_timeout_s must be > 0"};
  if (!positive(c.gate_ground_m())) return Error{"fusion.gate_ground_m must be > 0"};
  if (!(c.gate_reprojection_px() >= 0)) return Error{"fusion.gate_reprojection_px must be >= 0"};
  if (c.gate_reprojection_px() == 0 && !positive(c.gate_reprojection_height()))
    return Error{"fusion.gate_reprojection_height must be > 0"};
  if (c.confirm_hits() < 1) return Error{"fusion.confirm_hits must be >= 1"};
  if (c.confirm_min_cameras() < 0) return Error{"fusion.confirm_min_cameras must be >= 0"};
  if (!(c.contradicted_max_s() >= 0)) return Error{"fusion.contradicted_max_s must be >= 0"};
  if (!(c.reidentify_s() >= 0)) return Error{"fusion.reidentify_s must be >= 0"};
  if (!(c.look_gate() >= 0 && c.look_gate() <= 1)) return Error{"fusion.look_gate must be within 0..1"};
  if (!(c.look_cost() >= 0)) return Error{"fusion.look_cost must be >= 0"};
  if (!(c.reidentify_distance() >= 0 && c.reidentify_distance() <= 1))
    return Error{"fusion.reidentify_distance must be within 0..1"};
  if (!(c.max_coast_s() >= 0)) return Error{"fusion.max_coast_s must be >= 0"};
  if (!(c.tentative_max_coast_s() >= 0)) return Error{"fusion.tentative_max_coast_s must be >= 0"};
  if (!positive(c.process_noise())) return Error{"fusion.process_noise must be > 0"};
  if (!positive(c.measurement_noise_m())) return Error{"fusion.measurement_noise_m must be > 0"};
  if (!positive(c.single_camera_noise_m())) return Error{"fusion.single_camera_noise_m must be > 0"};
  if (!positive(c.pixel_noise())) return Error{"fusion.pixel_noise must be > 0"};
  if (!positive(c.initial_speed_sigma())) return Error{"fusion.initial_speed_sigma must be > 0"};
  if (!(c.body_radius_m() >= 0) || !(c.foot_radius_m() >= 0))
    return Error{"fusion.body_radius_m and foot_radius_m must be >= 0"};
  if (!positive(c.default_height_m())) return Error{"fusion.default_height_m must be > 0"};
  if (!(c.merge_distance_m() >= 0)) return Error{"fusion.merge_distance_m must be >= 0"};
  return true;
}

}  // namespace

struct Fusion::State {
  config::FusionConfig config;
  std::vector<geometry::CameraModel> cameras;
  std::vector<CameraBuffer> buffers;
  std::unordered_map<std::string, int> camera_index;
  std::vector<std::unordered_map<std::uint64_t, Memory>> memory;  // per camera: 2-D track id -> target
  std::vector<Track3D> targets;
  std::vector<Lost> lost;
  std::uint64_t next_id = 1;
  std::uint64_t step = 0;
  Nanos last_step_ns = std::numeric_limits<Nanos>::min();
  std::uint64_t unknown_camera_frames = 0;
  std::uint64_t late_frames = 0;

  // Per-step scratch, kept to avoid allocations.
  std::vector<Observation> observations;
  std::vector<cv::Point2d> pixels, normalized, feet;
  std::vector<int> unassigned;
  std::vector<double> costs;
  std::vector<int> assignment;
  AssignmentScratch hungarian;
  std::unordered_map<std::uint64_t, int> target_of_id;
  std::vector<PointView> views;
  BodyModel body;
  // Per camera this step: used (a frame in the sync window) and the boxes
  // of all its 2-D tracks but deleted ones (coasting, tentative and cut ones
  // too: the tracker believes someone is there).
  std::vector<char> camera_used;
  std::vector<std::vector<cv::Rect2d>> boxes;
  std::vector<cv::Rect2d> expected;  // scratch: per target, its body's box in one camera

  Targets fuse(const Observations& arrived, Nanos step_ns);
  void buffer(const Observations& arrived);
  void align(Nanos step_ns, Targets* out);
  void predict(Nanos step_ns);
  bool gateAndCost(const Observation& o, const Track3D& t, double* cost, double widen = 1) const;
  double pixelGate(const geometry::CameraModel& camera, const cv::Point2d& ground) const;
  std::optional<PointEstimate> footOnGround(std::span<PointView> of, std::span<const cv::Point2d> bottoms,
                                            double height) const;
  void assignRemembered();
  void assignByHungarian();
  void startTargets(Nanos step_ns);
  void updateTargets(Nanos step_ns);
  void weighEvidence(Nanos step_ns);
  void mergeDuplicates(Nanos step_ns);
  bool inseparable(const Track3D& a, const Track3D& b) const;
  bool measure(Track3D& t, cv::Vec2d* z, cv::Matx22d* R);
  void noteStanding(Nanos step_ns);
  void reclaimStolen(Nanos step_ns);
  void reidentify(Nanos step_ns);
  void rememberAndPrune(Nanos step_ns);
  void report(Targets* out);
};

Expected<Fusion> Fusion::create(const config::FusionConfig& config, std::vector<geometry::CameraModel> cameras) {
  if (cameras.empty()) return Error{"fusion: no calibrated cameras"};
  if (cameras.size() > kMaxCameras)
    return Error{"fusion: at most " + std::to_string(kMaxCameras) + " cameras, got " + std::to_string(cameras.size())};
  auto ok = checkConfig(config);
  if (!ok) return Error{ok.error().str()};
  auto state = std::make_unique<State>();
  state->config = config;
  state->body = {config.body_radius_m(), config.foot_radius_m()};
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    if (!state->camera_index.emplace(cameras[i].id(), static_cast<int>(i)).second)
      return Error{"fusion: duplicate camera id '" + cameras[i].id() + "'"};
    state->buffers.emplace_back(cameras[i].id());
  }
  state->memory.resize(cameras.size());
  state->cameras = std::move(cameras);
  return Fusion(std::move(state));
}

Fusion::Fusion(std::unique_ptr<State> state) : state_(std::move(state)) {}
Fusion::Fusion(Fusion&&) noexcept = default;
Fusion& Fusion::operator=(Fusion&&) noexcept = default;
Fusion::~Fusion() = default;

Targets Fusion::fuse(const Observations& arrived, Nanos step_time_ns) { return state_->fuse(arrived, step_time_ns); }
std::uint64_t Fusion::unknownCameraFrames() const { return state_->unknown_camera_frames; }
std::uint64_t Fusion::lateFrames() const { return state_->late_frames; }

Targets Fusion::State::fuse(const Observations& arrived, Nanos step_ns) {
  Targets out;
  out.time_ns = step_ns;
  out.step = ++step;
  buffer(arrived);
  align(step_ns, &out);
  predict(step_ns);
  assignRemembered();
  assignByHungarian();
  startTargets(step_ns);
  updateTargets(step_ns);
  weighEvidence(step_ns);
  mergeDuplicates(step_ns);
  noteStanding(step_ns);
  reclaimStolen(step_ns);
  reidentify(step_ns);
  rememberAndPrune(step_ns);
  report(&out);
  last_step_ns = step_ns;
  return out;
}

void Fusion::State::buffer(const Observations& arrived) {
  const Nanos window = fromSeconds(config.sync_window_s());
  for (const auto& frame : arrived) {
    const auto it = camera_index.find(frame.camera_id);
    if (it == camera_index.end()) {
      ++unknown_camera_frames;
      continue;
    }
    // Too old for any step from now on (steps only move forward).
    if (last_step_ns != std::numeric_limits<Nanos>::min() && frame.capture_time_ns < last_step_ns - window) {
      ++late_frames;
      continue;
    }
    buffers[static_cast<std::size_t>(it->second)].add(frame);
  }
}

namespace {

constexpr double kEdgePx = 1.5;  // a box this close to the bottom or a side of the image is cut by it

bool cutByImageEdge(const cv::Rect2d& box, cv::Size image) {
  return box.y + box.height >= image.height - kEdgePx || box.x <= kEdgePx - 1.0 ||
         box.x + box.width >= image.width - kEdgePx;
}

}  // namespace

void Fusion::State::align(Nanos step_ns, Targets* out) {
  const Nanos window = fromSeconds(config.sync_window_s());
  const Nanos timeout = fromSeconds(config.camera_timeout_s());
  observations.clear();
  out->cameras.resize(cameras.size());
  camera_used.assign(cameras.size(), 0);
  boxes.resize(cameras.size());
  for (auto& b : boxes) b.clear();
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    CameraBuffer& buf = buffers[c];
    CameraTiming& timing = out->cameras[c];
    if (buf.silent(step_ns, timeout)) memory[c].clear();  // its trackers' ids may not come back
    const CameraTracks* frame = buf.nearest(step_ns, window, &timing);
    if (frame != nullptr) {
      camera_used[c] = 1;
      if (out->oldest_capture_ns == 0 || frame->capture_time_ns < out->oldest_capture_ns)
        out->oldest_capture_ns = frame->capture_time_ns;
      const double dt = toSeconds(step_ns - frame->capture_time_ns);
      const std::size_t first = observations.size();
      pixels.clear();
      for (const Track2D& track : frame->tracks) {
        if (track.state == TrackState::kDeleted) {
          memory[c].erase(track.id);
          continue;
        }
        boxes[c].push_back(predictTrack(track, dt).box);
        // A coasting 2-D track's box is its tracker's prediction, not a
        // measurement; its memory entry is kept. A tentative one is often
        // a passing blob (shadow, noise) its tracker has not confirmed.
        if (track.state == TrackState::kCoasting) continue;
        if (track.state == TrackState::kTentative && !config.use_tentative_tracks()) continue;
        // A box cut by the bottom or a side of the image does not end at
        // the person's feet: its bottom centre is no ground point (a
        // person walking out of view made a false target nearer the
        // camera). Its memory entry is kept.
        if (cutByImageEdge(track.box, cameras[c].imageSize())) continue;
        const Track2D moved = predictTrack(track, dt);
        Observation o;
        o.camera = static_cast<int>(c);
        o.track_id = track.id;
        o.foot_px = moved.foot;
        o.head_px = {moved.box.x + moved.box.width / 2, moved.box.y};
        o.look = &track.appearance;
        observations.push_back(o);
        pixels.push_back(o.foot_px);
        pixels.push_back(o.head_px);
      }
      normalized.resize(pixels.size());
      cameras[c].undistort(pixels, normalized);
      std::size_t keep = first;
      for (std::size_t i = first; i < observations.size(); ++i) {
        Observation& o = observations[i];
        o.foot_n = normalized[2 * (i - first)];
        o.head_n = normalized[2 * (i - first) + 1];
        const auto hit = cameras[c].groundHitNormalized(o.foot_n);
        if (!hit) continue;  // foot at or above the horizon: no ground point
        o.ground = *hit;
        observations[keep++] = o;
      }
      observations.resize(keep);
    }
    buf.dropOlderThan(step_ns - window);
  }
}

void Fusion::State::predict(Nanos step_ns) {
  target_of_id.clear();
  for (std::size_t i = 0; i < targets.size(); ++i) {
    Track3D& t = targets[i];
    t.filter.predict(toSeconds(step_ns - t.time_ns), config.process_noise());
    t.time_ns = step_ns;
    const cv::Vec2d p = t.filter.position();
    t.predicted = {p[0], p[1]};
    const cv::Matx22d P = t.filter.positionCovariance();
    // Largest eigenvalue of the 2x2 covariance.
    const double mean = (P(0, 0) + P(1, 1)) / 2;
    const double spread = std::sqrt(std::max(0.0, (P(0, 0) - P(1, 1)) * (P(0, 0) - P(1, 1)) / 4 + P(0, 1) * P(0, 1)));
    const double sigma = std::sqrt(mean + spread);
    t.gate_m = std::hypot(config.gate_ground_m(), kGateSigmas * sigma);
    t.cameras = 0;
    t.observations.clear();
    target_of_id[t.id] = static_cast<int>(i);
  }
}

// The reprojection gate at a ground point of one camera, pixels: a share
// (gate_reprojection_height) of the image height of a person standing
// there, or gate_reprojection_px when set. A 2-D tracker's box errs in
// proportion to the person's size in the image, so a fixed pixel gate is
// loose far from a camera and cuts real views near it.
double Fusion::State::pixelGate(const geometry::CameraModel& camera, const cv::Point2d& ground) const {
  if (config.gate_reprojection_px() > 0) return config.gate_reprojection_px();
  const auto foot = camera.projectNormalized({ground.x, ground.y, 0});
  const auto head = camera.projectNormalized({ground.x, ground.y, config.default_height_m()});
  if (!foot || !head) return 0;
  return config.gate_reprojection_height() * distance(*foot, *head) * camera.focalPx();
}

// The ground point of a body whose box bottoms are `feet` (normalized, one
// per view): triangulated, then the body model's offset between box bottom
// and ground point removed at that point and triangulated again (the offset
// changes by ~r/distance per metre: two rounds reach ~1 mm). `views` holds
// the corrected points on return.
std::optional<PointEstimate> Fusion::State::footOnGround(std::span<PointView> of, std::span<const cv::Point2d> bottoms,
                                                         double height) const {
  for (std::size_t k = 0; k < of.size(); ++k) of[k].normalized = bottoms[k];
  auto foot = triangulateOnGround(of);
  if (body.empty()) return foot;
  for (int round = 0; round < 2 && foot; ++round) {
    const cv::Point2d at(foot->point.x, foot->point.y);
    for (std::size_t k = 0; k < of.size(); ++k)
      of[k].normalized = bottoms[k] - footOffsetNormalized(*of[k].camera, at, height, body);
    foot = triangulateOnGround(of);
  }
  return foot;
}

// Gates: foot point on the ground within the target's gate, and the target's
// predicted foot reprojected into the camera within the pixel gate (scaled
// like the ground gate for an uncertain target).
bool Fusion::State::gateAndCost(const Observation& o, const Track3D& t, double* cost, double widen) const {
  // Cheap test first: the body-model offset moves a foot point by well
  // under a metre.
  const double gate_m = t.gate_m * widen;
  if (distance(o.ground.point, t.predicted) > gate_m + 1.0) return false;
  const geometry::CameraModel& camera = cameras[static_cast<std::size_t>(o.camera)];
  const auto projected = camera.projectNormalized({t.predicted.x, t.predicted.y, 0});
  if (!projected) return false;
  // The box bottom the target would make here, against the observed one.
  const double height = t.height_samples > 0 ? t.height_m : config.default_height_m();
  const cv::Point2d foot_n = o.foot_n - footOffsetNormalized(camera, t.predicted, height, body);
  const auto hit = camera.groundHitNormalized(foot_n);
  if (!hit) return false;
  const double ground = distance(hit->point, t.predicted);
  if (ground > gate_m) return false;
  const double px = distance(*projected, foot_n) * camera.focalPx();
  const double gate_px = pixelGate(camera, t.predicted) * gate_m / config.gate_ground_m();
  if (px > gate_px) return false;
  *cost = (ground / gate_m) * (ground / gate_m) + (px / gate_px) * (px / gate_px);
  // A look unlike the target's: costlier, and no match at all beyond
  // look_gate (a remembered track keeps its target whatever it looks like
  // now: its tracker vouches for it).
  if (const auto d = appearance::distance(*o.look, t.look)) {
    if (widen == 1 && *d > config.look_gate()) return false;
    *cost += config.look_cost() * *d * *d;
  }
  return true;
}

void Fusion::State::assignRemembered() {
  for (std::size_t i = 0; i < observations.size(); ++i) {
    Observation& o = observations[i];
    const auto& mem = memory[static_cast<std::size_t>(o.camera)];
    const auto m = mem.find(o.track_id);
    if (m == mem.end()) continue;
    const auto t = target_of_id.find(m->second.global_id);
    if (t == target_of_id.end()) continue;
    Track3D& target = targets[static_cast<std::size_t>(t->second)];
    double cost = 0;
    if (!gateAndCost(o, target, &cost, kRememberedWiden)) continue;
    const CameraMask bit = CameraMask{1} << o.camera;
    if (target.cameras & bit) {
      // Two tracks of one camera remembered for the same target (the
      // tracker split it): the cheaper one stays.
      auto other = std::find_if(target.observations.begin(), target.observations.end(), [&](int k) {
        return observations[static_cast<std::size_t>(k)].camera == o.camera;
      });
      Observation& rival = observations[static_cast<std::size_t>(*other)];
      if (rival.cost <= cost) continue;
      rival.target = -1;
      *other = static_cast<int>(i);
    } else {
      target.cameras |= bit;
      target.observations.push_back(static_cast<int>(i));
    }
    o.target = t->second;
    o.cost = cost;
  }
}

void Fusion::State::assignByHungarian() {
  if (targets.empty()) return;
  std::vector<int> open_targets;
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    unassigned.clear();
    for (std::size_t i = 0; i < observations.size(); ++i)
      if (observations[i].camera == static_cast<int>(c) && observations[i].target < 0)
        unassigned.push_back(static_cast<int>(i));
    if (unassigned.empty()) continue;
    const CameraMask bit = CameraMask{1} << c;
    open_targets.clear();
    for (std::size_t k = 0; k < targets.size(); ++k)
      if (!(targets[k].cameras & bit)) open_targets.push_back(static_cast<int>(k));
    if (open_targets.empty()) continue;
    const int rows = static_cast<int>(unassigned.size()), cols = static_cast<int>(open_targets.size());
    costs.assign(static_cast<std::size_t>(rows * cols), kInfeasible);
    bool any = false;
    for (int r = 0; r < rows; ++r)
      for (int k = 0; k < cols; ++k) {
        double cost = 0;
        if (gateAndCost(observations[static_cast<std::size_t>(unassigned[static_cast<std::size_t>(r)])],
                        targets[static_cast<std::size_t>(open_targets[static_cast<std::size_t>(k)])], &cost)) {
          costs[static_cast<std::size_t>(r * cols + k)] = cost;
          any = true;
        }
      }
    if (!any) continue;
    solveAssignment(costs, rows, cols, &hungarian, &assignment);
    for (int r = 0; r < rows; ++r) {
      const int k = assignment[static_cast<std::size_t>(r)];
      if (k < 0) continue;
      const int ti = open_targets[static_cast<std::size_t>(k)];
      const int oi = unassigned[static_cast<std::size_t>(r)];
      Observation& o = observations[static_cast<std::size_t>(oi)];
      o.target = ti;
      o.cost = costs[static_cast<std::size_t>(r * cols + k)];
      targets[static_cast<std::size_t>(ti)].cameras |= bit;
      targets[static_cast<std::size_t>(ti)].observations.push_back(oi);
    }
  }
}

// Left-over observations are clustered across cameras: pairs within the
// ground gate whose two-view ground triangulation reprojects within the
// pixel gate in both cameras, merged cheapest first (complete linkage, one
// track per camera). Each cluster starts a tentative target.
void Fusion::State::startTargets(Nanos step_ns) {
  unassigned.clear();
  for (std::size_t i = 0; i < observations.size(); ++i)
    if (observations[i].target < 0) unassigned.push_back(static_cast<int>(i));
  if (unassigned.empty()) return;
  const std::size_t n = unassigned.size();
  std::vector<char> compatible(n * n, 0);
  struct Edge {
    double cost;
    std::size_t a, b;
  };
  std::vector<Edge> edges;
  for (std::size_t a = 0; a < n; ++a) {
    const Observation& oa = observations[static_cast<std::size_t>(unassigned[a])];
    for (std::size_t b = a + 1; b < n; ++b) {
      const Observation& ob = observations[static_cast<std::size_t>(unassigned[b])];
      if (oa.camera == ob.camera) continue;
      const double ground = distance(oa.ground.point, ob.ground.point);
      if (ground > config.gate_ground_m()) continue;
      PointView pair[2] = {{&cameras[static_cast<std::size_t>(oa.camera)], {}},
                           {&cameras[static_cast<std::size_t>(ob.camera)], {}}};
      const cv::Point2d bottoms[2] = {oa.foot_n, ob.foot_n};
      const auto point = footOnGround(pair, bottoms, config.default_height_m());
      if (!point) continue;
      // rms of two views <= gate means neither is far beyond it; check both.
      const cv::Point2d at(point->point.x, point->point.y);
      bool within = true;
      double cost = ground / config.gate_ground_m();
      for (const auto& v : pair) {
        const auto p = v.camera->projectNormalized(point->point);
        const double gate_px = pixelGate(*v.camera, at);
        const double px = p ? distance(*p, v.normalized) * v.camera->focalPx() : 1e9;
        within = within && px <= gate_px;
        cost += px / gate_px / 2;
      }
      if (const auto d = appearance::distance(*oa.look, *ob.look)) {
        within = within && *d <= config.look_gate();
        cost += config.look_cost() * *d;
      }
      if (!within) continue;
      compatible[a * n + b] = compatible[b * n + a] = 1;
      edges.push_back({cost, a, b});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) { return x.cost < y.cost; });
  std::vector<std::size_t> cluster(n);
  std::iota(cluster.begin(), cluster.end(), std::size_t{0});
  std::vector<CameraMask> mask(n);
  std::vector<std::vector<std::size_t>> members(n);
  for (std::size_t a = 0; a < n; ++a) {
    mask[a] = CameraMask{1} << observations[static_cast<std::size_t>(unassigned[a])].camera;
    members[a] = {a};
  }
  for (const Edge& e : edges) {
    const std::size_t ca = cluster[e.a], cb = cluster[e.b];
    if (ca == cb || (mask[ca] & mask[cb])) continue;
    bool all = true;
    for (std::size_t x : members[ca])
      for (std::size_t y : members[cb]) all = all && compatible[x * n + y];
    if (!all) continue;
    for (std::size_t y : members[cb]) {
      cluster[y] = ca;
      members[ca].push_back(y);
    }
    members[cb].clear();
    mask[ca] |= mask[cb];
  }
  for (std::size_t c = 0; c < n; ++c) {
    if (members[c].empty()) continue;
    Track3D t;
    t.id = next_id++;
    t.first_seen_ns = step_ns;
    t.time_ns = step_ns;
    t.cameras = mask[c];
    const int index = static_cast<int>(targets.size());
    for (std::size_t m : members[c]) {
      const int oi = unassigned[m];
      t.observations.push_back(oi);
      observations[static_cast<std::size_t>(oi)].target = index;
    }
    // The filter starts at the first measurement (updateTargets).
    t.hits = 0;
    t.filter.init({0, 0}, cv::Matx22d::eye(), config.initial_speed_sigma());
    targets.push_back(std::move(t));
  }
}

// Triangulates a target's observations into a ground measurement z with
// covariance R. Views reprojecting beyond the pixel gate are dropped (worst
// first) until the rest agree. False when nothing is left.
bool Fusion::State::measure(Track3D& t, cv::Vec2d* z, cv::Matx22d* R) {
  while (!t.observations.empty()) {
    views.clear();
    feet.clear();
    for (int oi : t.observations) {
      const Observation& o = observations[static_cast<std::size_t>(oi)];
      views.push_back({&cameras[static_cast<std::size_t>(o.camera)], {}});
      feet.push_back(o.foot_n);
    }
    const auto foot = footOnGround(views, feet, t.height_samples > 0 ? t.height_m : config.default_height_m());
    if (!foot) return false;
    // The view furthest beyond its gate goes first.
    const cv::Point2d at(foot->point.x, foot->point.y);
    double worst = -1;
    std::size_t worst_k = 0;
    for (std::size_t k = 0; k < views.size(); ++k) {
      Observation& o = observations[static_cast<std::size_t>(t.observations[k])];
      const auto p = views[k].camera->projectNormalized(foot->point);
      o.reprojection_px = p ? distance(*p, views[k].normalized) * views[k].camera->focalPx() : 1e9;
      const double excess = o.reprojection_px / pixelGate(*views[k].camera, at);
      if (excess > worst) {
        worst = excess;
        worst_k = k;
      }
    }
    if (views.size() > 1 && worst > 1) {
      observations[static_cast<std::size_t>(t.observations[worst_k])].target = -1;
      t.observations.erase(t.observations.begin() + static_cast<std::ptrdiff_t>(worst_k));
      continue;
    }
    // Each camera's ground point: pixel noise through the ground Jacobian
    // plus the per-camera (or single-camera) ground noise; combined by
    // information.
    const double sigma_m = views.size() == 1 ? config.single_camera_noise_m() : config.measurement_noise_m();
    const double px2 = config.pixel_noise() * config.pixel_noise();
    cv::Matx22d info = cv::Matx22d::zeros();
    for (int oi : t.observations) {
      const Observation& o = observations[static_cast<std::size_t>(oi)];
      const cv::Matx22d C = o.ground.jacobian * o.ground.jacobian.t() * px2 + cv::Matx22d::eye() * (sigma_m * sigma_m);
      info += C.inv();
    }
    *R = info.inv();
    *z = {foot->point.x, foot->point.y};
    t.residual_px = foot->rms_px;
    t.cameras = 0;
    for (int oi : t.observations) t.cameras |= CameraMask{1} << observations[static_cast<std::size_t>(oi)].camera;
    // Height from the head points (top centre of the boxes).
    views.clear();
    for (int oi : t.observations) {
      const Observation& o = observations[static_cast<std::size_t>(oi)];
      views.push_back({&cameras[static_cast<std::size_t>(o.camera)], o.head_n});
    }
    std::optional<double> height;
    if (views.size() >= 2) {
      if (const auto head = triangulatePoint(views)) height = head->point.z;
    }
    if (!height) height = heightAbove({foot->point.x, foot->point.y}, views);
    if (height && *height > 0) {
      t.height_samples = std::min(t.height_samples + 1, kHeightSamples);
      t.height_m += (*height - t.height_m) / t.height_samples;
    }
    return true;
  }
  return false;
}

void Fusion::State::updateTargets(Nanos step_ns) {
  for (Track3D& t : targets) {
    cv::Vec2d z;
    cv::Matx22d R;
    t.measured = false;
    if (!t.observations.empty() && measure(t, &z, &R)) {
      t.measured = true;
      t.z = z;
      t.R = R;
      if (t.hits == 0)
        t.filter.init(z, R, config.initial_speed_sigma());
      else
        t.filter.update(z, R);
      ++t.hits;
      t.last_seen_ns = step_ns;
      for (int oi : t.observations)
        appearance::blend(&t.look, &t.look_weight, *observations[static_cast<std::size_t>(oi)].look, kLookWindow);
      t.max_cameras = std::max(t.max_cameras, std::popcount(t.cameras));
      if (t.state == TargetState::kCoasting) t.state = TargetState::kConfirmed;
      continue;
    }
    t.cameras = 0;
    t.observations.clear();
    t.residual_px = 0;
    const double unseen_s = toSeconds(step_ns - t.last_seen_ns);
    if (t.hits == 0 || (t.state == TargetState::kTentative && unseen_s > config.tentative_max_coast_s()) ||
        (t.state != TargetState::kTentative && unseen_s > config.max_coast_s()))
      t.state = TargetState::kDeleted;
    else if (t.state == TargetState::kConfirmed)
      t.state = TargetState::kCoasting;
  }
}

namespace {

// The box lies in the image, clear of its edges (a camera sees the whole body).
bool insideImage(const cv::Rect2d& box, cv::Size image) {
  return box.x > kEdgePx && box.y > kEdgePx && box.x + box.width < image.width - kEdgePx &&
         box.y + box.height < image.height - kEdgePx;
}

// Share of `box` that `other` covers.
double covered(const cv::Rect2d& box, const cv::Rect2d& other) {
  return box.area() > 0 ? (box & other).area() / box.area() : 0;
}

// A body's box covered this much by a nearer one is hidden; a box of the
// camera's covering this much of it is someone there.
constexpr double kHiddenShare = 0.5;
constexpr double kThereShare = 0.3;
// Two bodies' boxes overlapping this much (IoU) are one box to a tracker.
constexpr double kSameBoxIoU = 0.3;

}  // namespace

// What the cameras say about each target: a camera used this step whose
// image holds the target's whole body (a person of default_height_m at its
// position), not hidden behind a nearer target, either saw it (one of its
// 2-D tracks is the target's) or contradicts it (no box of that camera, of
// any track state, covers where the body would be). A target seen by fewer
// cameras than contradict it is weak, and so is a tentative one seen by one
// camera while another contradicts it; weak for longer than
// contradicted_max_s it is deleted (a wrong cross-camera cluster, one
// camera's false track, a target that lost its person). Confirmation asks
// for confirm_hits steps and one step seen by confirm_min_cameras cameras,
// or (0) by two where two cameras can say.
void Fusion::State::weighEvidence(Nanos step_ns) {
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    if (!camera_used[c]) continue;
    const geometry::CameraModel& camera = cameras[c];
    const CameraMask bit = CameraMask{1} << c;
    expected.assign(targets.size(), cv::Rect2d());
    for (std::size_t i = 0; i < targets.size(); ++i) {
      const Track3D& t = targets[i];
      if (t.state == TargetState::kDeleted || t.hits == 0) continue;
      const cv::Point2d at = t.measured ? cv::Point2d(t.z[0], t.z[1]) : t.predicted;
      if (const auto box = bodyBox(camera, at, config.default_height_m(), body)) expected[i] = *box;
    }
    for (std::size_t i = 0; i < targets.size(); ++i) {
      Track3D& t = targets[i];
      if (t.state == TargetState::kDeleted || t.hits == 0) continue;
      if (t.cameras & bit) {
        ++t.seen;
        ++t.clear;
        continue;
      }
      const cv::Rect2d& e = expected[i];
      if (e.area() <= 0 || !insideImage(e, camera.imageSize())) continue;
      const cv::Point2d at = t.measured ? cv::Point2d(t.z[0], t.z[1]) : t.predicted;
      const double depth = camera.toCamera({at.x, at.y, 0})[2];
      bool hidden = false;
      for (std::size_t j = 0; j < targets.size() && !hidden; ++j) {
        if (j == i || expected[j].area() <= 0) continue;
        const Track3D& u = targets[j];
        const cv::Point2d uat = u.measured ? cv::Point2d(u.z[0], u.z[1]) : u.predicted;
        hidden = camera.toCamera({uat.x, uat.y, 0})[2] < depth && covered(e, expected[j]) > kHiddenShare;
      }
      if (hidden) continue;
      ++t.clear;
      bool there = false;
      for (const cv::Rect2d& b : boxes[c]) there = there || covered(e, b) > kThereShare;
      if (!there) ++t.contradicted;
    }
  }
  for (Track3D& t : targets) {
    if (t.state == TargetState::kDeleted || t.hits == 0) continue;
    const int asked = config.confirm_min_cameras() > 0 ? config.confirm_min_cameras()
                                                       : std::clamp(t.clear, 1, 2);
    t.strong = t.strong || (t.measured && t.seen >= asked);
    // A tentative target needs two views against one contradiction; a
    // confirmed one is kept until more cameras contradict it than see it
    // (fusion knows nothing of pillars and signs: a person behind one, in
    // one camera's view, is contradicted there while another sees them).
    const bool weak = t.state == TargetState::kTentative ? t.contradicted > 0 && (t.seen < 2 || t.contradicted > t.seen)
                                                         : t.contradicted > t.seen;
    if (!weak)
      t.weak_since = -1;
    else if (t.weak_since < 0)
      t.weak_since = step_ns;
    if (weak && toSeconds(step_ns - t.weak_since) >= config.contradicted_max_s()) {
      t.state = TargetState::kDeleted;
    } else if (t.state == TargetState::kTentative && t.measured && t.hits >= config.confirm_hits() && t.strong &&
               !weak) {
      t.state = TargetState::kConfirmed;
      t.ever_confirmed = t.just_confirmed = true;
    }
    t.seen = t.contradicted = t.clear = 0;
  }
}

// No camera that sees either of two targets would show them apart: their
// bodies' boxes overlap there (IoU above kSameBoxIoU). Two people standing
// close together make two boxes in the cameras that see them side by side,
// so however close they stand they are not one target; a target made twice
// (its views split into two clusters) is the same box in every camera.
bool Fusion::State::inseparable(const Track3D& a, const Track3D& b) const {
  const CameraMask both = a.cameras | b.cameras;
  const cv::Point2d pa(a.z[0], a.z[1]), pb(b.z[0], b.z[1]);
  for (std::size_t c = 0; c < cameras.size(); ++c) {
    if (!(both & (CameraMask{1} << c))) continue;
    const auto ea = bodyBox(cameras[c], pa, config.default_height_m(), body);
    const auto eb = bodyBox(cameras[c], pb, config.default_height_m(), body);
    if (!ea || !eb) continue;
    const double inter = (*ea & *eb).area();
    if (inter < kSameBoxIoU * (ea->area() + eb->area() - inter)) return false;
  }
  return true;
}

namespace {

// A target made twice follows one person: its two velocities agree within
// their uncertainty and what one body's two estimates differ by
// (kSameBodySpeed, m/s). Beyond that (chi-square, 2 degrees of freedom,
// 99 %) they are two people passing each other: a runner past a walker
// was merged into the walker and made again 0.1 s later, without the
// speed it had shown (its running alarm came 2.7 s late).
constexpr double kSameBodySpeed = 0.5;
constexpr double kApartChi2 = 9.21;

bool movingApart(const detail::GroundKalman& a, const detail::GroundKalman& b) {
  const cv::Vec2d dv = a.velocity() - b.velocity();
  const cv::Matx22d S =
      a.velocityCovariance() + b.velocityCovariance() + cv::Matx22d::eye() * (kSameBodySpeed * kSameBodySpeed);
  return (dv.t() * S.inv() * dv)(0) > kApartChi2;
}

}  // namespace

void Fusion::State::mergeDuplicates(Nanos step_ns) {
  const double limit = config.merge_distance_m();
  if (!(limit > 0)) return;
  // Where a confirmed target stands, having stood there for kStillFor, or
  // stood until it moved off within kStealWindow: a standing person's place.
  const auto place = [&](const Track3D& t) -> std::optional<cv::Point2d> {
    if (t.stoodLong(step_ns)) return t.stillPlace();
    if (t.state != TargetState::kTentative && t.left_ns >= 0 && toSeconds(step_ns - t.left_ns) <= kStealWindow)
      return t.left_from;
    return std::nullopt;
  };
  for (std::size_t i = 0; i < targets.size(); ++i) {
    for (std::size_t j = i + 1; j < targets.size(); ++j) {
      Track3D& a = targets[i];
      Track3D& b = targets[j];
      if (!a.measured || !b.measured || a.state == TargetState::kDeleted || b.state == TargetState::kDeleted) continue;
      if ((a.cameras & b.cameras) != 0) continue;  // both seen by one camera: two objects
      if (cv::norm(a.z - b.z) > limit) continue;
      // A tentative target's velocity is a few steps of a cluster that may
      // be a split of one person: it is merged on place alone.
      if (a.state != TargetState::kTentative && b.state != TargetState::kTentative && movingApart(a.filter, b.filter))
        continue;
      // Two that each stood still for kStillFor, at places further apart
      // than kStillRadius, are two people side by side, even where every
      // camera sees them as one box: one of them is pulled off its place
      // by a 2-D track that a passer-by's box took over (platform: a
      // person waiting lost their dwell so).
      const auto pa = place(a), pb = place(b);
      if (pa && pb && distance(*pa, *pb) > kStillRadius) continue;
      const bool keep_a = a.hits > b.hits || (a.hits == b.hits && a.id < b.id);
      Track3D& keep = keep_a ? a : b;
      Track3D& drop = keep_a ? b : a;
      if (!inseparable(a, b)) continue;
      // The dropped target's measurement is a second, independent one of
      // the kept target's state.
      if (keep.hits > 1) keep.filter.update(drop.z, drop.R);
      const int keep_index = static_cast<int>(keep_a ? i : j);
      for (int oi : drop.observations) observations[static_cast<std::size_t>(oi)].target = keep_index;
      keep.observations.insert(keep.observations.end(), drop.observations.begin(), drop.observations.end());
      keep.cameras |= drop.cameras;
      keep.hits = std::max(keep.hits, drop.hits);
      if (keep.hits >= config.confirm_hits()) keep.state = TargetState::kConfirmed;
      drop.observations.clear();
      drop.cameras = 0;
      drop.measured = false;
      drop.state = TargetState::kDeleted;
      drop.merged = true;
    }
  }
}

// Where each measured target stands, and where a confirmed one stood for
// kStillFor before it moved off.
void Fusion::State::noteStanding(Nanos step_ns) {
  for (Track3D& t : targets) {
    if (!t.measured || t.state == TargetState::kDeleted) continue;
    const cv::Point2d at(t.z[0], t.z[1]);
    if (t.still_since >= 0 && distance(at, t.still_at) <= kStillRadius) {
      t.still_sum += at;
      ++t.still_count;
      continue;
    }
    if (t.stoodLong(step_ns)) {
      t.left_ns = step_ns;
      t.left_still_since = t.still_since;
      t.left_from = t.stillPlace();
    }
    t.still_since = step_ns;
    t.still_at = t.still_sum = at;
    t.still_count = 1;
    t.reclaim_checked = false;
  }
}

// A person standing still whose 2-D tracks a passer-by took (the trackers
// swap ids when two boxes merge and part) loses their target to the
// passer-by, and a new target is made where they stand: their dwell in a
// zone starts again, and the passer-by carries their id away. A confirmed
// target made where another stood for kStillFor, within kStealWindow of
// that one moving off, and standing there since for kStandProof, takes
// its id, first-seen time, look and height; the one that moved off goes on
// with the new id, and the 2-D tracks remembered for either follow the
// ids. (Looks cannot tell: a swapped 2-D track's look changes over a
// second or two, and one person's looks differ between cameras.)
void Fusion::State::reclaimStolen(Nanos step_ns) {
  const Nanos tolerance = fromSeconds(config.sync_window_s());
  for (Track3D& n : targets) {
    if (n.reclaim_checked || n.still_since < 0 || n.state == TargetState::kTentative ||
        n.state == TargetState::kDeleted || step_ns - n.still_since < fromSeconds(kStandProof))
      continue;
    n.reclaim_checked = true;  // once per stay
    // Made where it stands: a target come there and stopping is someone
    // stepping into the place of a person who just left.
    if (n.first_seen_ns < n.still_since - tolerance) continue;
    const cv::Point2d at = n.stillPlace();
    Track3D* from = nullptr;
    for (Track3D& o : targets) {
      if (&o == &n || o.state == TargetState::kDeleted || o.state == TargetState::kTentative || o.left_ns < 0) continue;
      if (std::abs(toSeconds(o.left_ns - n.still_since)) > kStealWindow || distance(o.left_from, at) > kStillRadius)
        continue;
      if (from == nullptr || o.left_ns > from->left_ns) from = &o;
    }
    if (from == nullptr) continue;
    Track3D& o = *from;
    const std::uint64_t reclaimed = o.id, given = n.id;
    for (auto& mem : memory)
      for (auto& [track, m] : mem) {
        if (m.global_id == reclaimed)
          m.global_id = given;
        else if (m.global_id == given)
          m.global_id = reclaimed;
      }
    std::swap(n.id, o.id);
    std::swap(n.first_seen_ns, o.first_seen_ns);
    // Its look and height so far are the standing person's too.
    n.look = std::move(o.look);
    n.look_weight = o.look_weight;
    if (o.height_samples > 0) {
      n.height_m = o.height_m;
      n.height_samples = o.height_samples;
    }
    o.look = Appearance{};
    o.look_weight = 0;
    o.height_m = o.height_samples = 0;
    n.still_since = o.left_still_since;
    n.just_confirmed = false;  // it has its identity: reidentify() must not give it another
    o.left_ns = o.left_still_since = -1;
  }
}

// Re-identification after an occlusion: a confirmed target deleted (lost
// for max_coast_s, or contradicted) leaves its look and place for
// reidentify_s; a target confirmed later within walking reach of it
// (gate_ground_m + kReachSpeed per second since) whose look is within
// reidentify_distance of it, the nearest such look, takes its global id.
// Nothing happens without appearances.
void Fusion::State::reidentify(Nanos step_ns) {
  const Nanos keep = fromSeconds(config.reidentify_s());
  std::erase_if(lost, [&](const Lost& l) { return step_ns - l.lost_ns > keep; });
  for (Track3D& t : targets) {
    if (!t.just_confirmed) continue;
    t.just_confirmed = false;
    if (!appearance::usable(t.look)) continue;
    const cv::Point2d at(t.z[0], t.z[1]);
    auto best = lost.end();
    double best_d = config.reidentify_distance();
    for (auto l = lost.begin(); l != lost.end(); ++l) {
      const double reach = config.gate_ground_m() + kReachSpeed * toSeconds(step_ns - l->lost_ns);
      if (l->lost_ns >= step_ns || distance(l->position, at) > reach) continue;
      const auto d = appearance::distance(t.look, l->look);
      if (d && *d <= best_d) {
        best_d = *d;
        best = l;
      }
    }
    if (best == lost.end()) continue;
    t.id = best->id;
    t.first_seen_ns = best->first_seen_ns;
    lost.erase(best);
  }
  for (const Track3D& t : targets)
    if (t.state == TargetState::kDeleted && t.ever_confirmed && !t.merged && appearance::usable(t.look)) {
      const cv::Vec2d p = t.filter.position();
      lost.push_back({t.id, t.first_seen_ns, step_ns, {p[0], p[1]}, t.look});
    }
}

void Fusion::State::rememberAndPrune(Nanos step_ns) {
  for (const Observation& o : observations) {
    if (o.target < 0) continue;
    const Track3D& t = targets[static_cast<std::size_t>(o.target)];
    memory[static_cast<std::size_t>(o.camera)][o.track_id] = {t.id, step_ns};
  }
  // A 2-D track not seen for as long as a target coasts is gone.
  const Nanos forget_before = step_ns - fromSeconds(config.max_coast_s() + config.sync_window_s());
  std::unordered_set<std::uint64_t> deleted;
  for (const Track3D& t : targets)
    if (t.state == TargetState::kDeleted) deleted.insert(t.id);
  for (auto& mem : memory)
    std::erase_if(mem, [&](const auto& entry) {
      return entry.second.last_seen_ns < forget_before || deleted.count(entry.second.global_id) > 0;
    });
}

void Fusion::State::report(Targets* out) {
  out->targets.reserve(targets.size());
  for (const Track3D& t : targets) {
    if (t.hits == 0) continue;  // started and rejected in the same step: never existed
    Target& r = out->targets.emplace_back();
    r.global_id = t.id;
    const cv::Vec2d p = t.filter.position(), v = t.filter.velocity();
    r.position = {p[0], p[1], 0};
    r.velocity = {v[0], v[1], 0};
    const cv::Matx22d P = t.filter.positionCovariance();
    r.covariance = {P(0, 0), P(0, 1), 0, P(1, 0), P(1, 1), 0, 0, 0, 0};
    r.residual_px = t.residual_px;
    r.state = t.state;
    r.height_m = t.height_m;
    r.first_seen_ns = t.first_seen_ns;
    for (std::size_t c = 0; c < cameras.size(); ++c)
      if (t.cameras & (CameraMask{1} << c)) r.cameras.push_back(cameras[c].id());
    for (int oi : t.observations) {
      const Observation& o = observations[static_cast<std::size_t>(oi)];
      r.tracks.push_back({cameras[static_cast<std::size_t>(o.camera)].id(), o.track_id, o.reprojection_px});
    }
  }
  std::erase_if(targets, [](const Track3D& t) { return t.state == TargetState::kDeleted; });
}

}  // namespace panoptes::fusion
