// The tracker's factory and its per-frame step (the stages in order);
// preprocessing, detection and the report.
#include "tracker_impl.hpp"

#include <algorithm>

#include <opencv2/imgproc.hpp>

#include "panoptes/common/time.hpp"

namespace panoptes::tracker {

const char* name(MatchMethod method) {
  switch (method) {
    case MatchMethod::kSqdiff: return "SQDIFF";
    case MatchMethod::kSqdiffNormed: return "SQDIFF_NORMED";
    case MatchMethod::kCcorr: return "CCORR";
    case MatchMethod::kCcorrNormed: return "CCORR_NORMED";
    case MatchMethod::kCcoeff: return "CCOEFF";
    case MatchMethod::kCcoeffNormed: return "CCOEFF_NORMED";
    case MatchMethod::kColor: return "COLOR";
    case MatchMethod::kDetection: return "DETECTION";
    case MatchMethod::kPrediction: return "PREDICTION";
  }
  return "?";
}

const char* name(TrackState state) {
  switch (state) {
    case TrackState::kTentative: return "TENTATIVE";
    case TrackState::kConfirmed: return "CONFIRMED";
    case TrackState::kCoasting: return "COASTING";
    case TrackState::kDeleted: return "DELETED";
  }
  return "?";
}

namespace {

MatchMethod fromConfig(config::MatchMethodConfig m) { return static_cast<MatchMethod>(static_cast<int>(m)); }

}  // namespace

// One frame: the stages in order. Each reads what the ones before it left
// in the tracks (this frame's fields of TrackData).
Tracks Tracker::Impl::step(const cv::Mat& frame, std::int64_t t_ns) {
  if (frame.empty() || (frame.type() != CV_8UC3 && frame.type() != CV_8UC1)) return {};
  if (frame.size() != size) restart(frame.size());
  const double dt = frames == 0 ? 0.0 : std::max(0.0, toSeconds(t_ns - last_ns));
  last_ns = t_ns;
  ++frames;
  preprocess(frame);
  std::vector<Blob> detections = detect(frame, dt);
  predict(dt);
  splitByTracks(detections);
  search();
  resolveDuplicates();
  associate(detections);
  update(detections, t_ns);
  spawn(detections, t_ns);
  mergeDuplicates();
  Tracks out = report();
  forgetDeleted();
  return out;
}

void Tracker::Impl::preprocess(const cv::Mat& frame) {
  if (frame.channels() == 3) {
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = frame;
  }
  bgr = &frame;
  const int k = config.blur_kernel();
  if (k > 1) {
    cv::GaussianBlur(gray, blurred, cv::Size(k, k), config.blur_sigma());
  } else {
    blurred = gray;
  }
  match_image = &blurred;
  have_blurred_bgr = false;
  if (config.match_in_color() && frame.channels() == 3) match_image = &blurredBgr(frame);
}

const cv::Mat& Tracker::Impl::blurredBgr(const cv::Mat& frame) {
  if (have_blurred_bgr) return blurred_bgr;
  const int k = config.blur_kernel();
  if (k > 1) {
    cv::GaussianBlur(frame, blurred_bgr, cv::Size(k, k), config.blur_sigma());
  } else {
    blurred_bgr = frame;
  }
  have_blurred_bgr = true;
  return blurred_bgr;
}

std::vector<Blob> Tracker::Impl::detect(const cv::Mat& frame, double interval_s) {
  if (!detector) return {};
  hold.clear();
  if (config.hold_tracked()) {
    const double m = config.hold_margin();
    for (const auto& t : tracks) {
      if (t->out.state != TrackState::kConfirmed && t->out.state != TrackState::kCoasting) continue;
      const cv::Rect2d& b = t->out.box;
      hold.emplace_back(b.x - m * b.width / 2, b.y - m * b.height / 2, b.width * (1 + m), b.height * (1 + m));
    }
  }
  return detector->detect(config.detect_in_color() && frame.channels() == 3 ? frame : gray, hold, interval_s);
}

void Tracker::Impl::splitByTracks(std::vector<Blob>& detections) const {
  if (!detector || !config.track_split() || tracks.size() < 2) return;
  std::vector<int> components;
  for (const Blob& b : detections) {
    if (b.component > 0 && std::find(components.begin(), components.end(), b.component) == components.end())
      components.push_back(b.component);
  }
  std::vector<Blob> out;
  std::vector<int> refitted;
  for (const int c : components) {
    cv::Rect2d whole;
    int parts = 0;
    for (const Blob& b : detections) {
      if (b.component != c) continue;
      whole = parts++ == 0 ? b.box : (whole | b.box);
    }
    std::vector<cv::Rect2d> seeds;
    for (const auto& t : tracks) {
      // Confirmed tracks only: a coasting one may be a person who left.
      if (t->out.state != TrackState::kConfirmed) continue;
      const cv::Rect2d& p = t->predicted;
      if (p.area() > 0 && (p & whole).area() >= 0.5 * p.area()) seeds.push_back(p);
    }
    if (seeds.size() < 2 || static_cast<int>(seeds.size()) <= parts) continue;
    const auto boxes = detector->refit(c, seeds, config.track_split_reach());
    int found = 0;
    for (const auto& b : boxes) found += b.has_value();
    if (found <= parts) continue;
    refitted.push_back(c);
    for (const auto& b : boxes) {
      if (b) out.push_back({*b, b->area(), c});
    }
  }
  if (refitted.empty()) return;
  for (const Blob& b : detections) {
    if (std::find(refitted.begin(), refitted.end(), b.component) == refitted.end()) out.push_back(b);
  }
  detections = std::move(out);
}

cv::Mat Tracker::Impl::cut(const cv::Mat& image, const cv::Rect2d& box) const {
  const cv::Rect r = cv::Rect(cv::Point(static_cast<int>(std::lround(box.x)), static_cast<int>(std::lround(box.y))),
                              cv::Size(static_cast<int>(std::lround(box.width)),
                                       static_cast<int>(std::lround(box.height)))) &
                     cv::Rect(0, 0, image.cols, image.rows);
  if (r.width < 4 || r.height < 4) return {};
  return image(r).clone();
}

void Tracker::Impl::restart(cv::Size new_size) {
  tracks.clear();
  size = new_size;
  if (!templateOnly()) detector.emplace(config, person_size);
  pending_templates.clear();
  for (int i = 0; i < static_cast<int>(given_templates.size()); ++i) pending_templates.push_back(i);
}

// Every track as reported this frame: a clean detection's box if it had
// one, else the filter's (the prediction's once deleted).
Tracks Tracker::Impl::report() {
  Tracks out;
  out.reserve(tracks.size());
  for (auto& t : tracks) {
    cv::Rect2d box = boxOf(t->kf.statePost);
    if (t->out.state == TrackState::kDeleted) box = t->predicted;
    else if (t->detected_box) box = *t->detected_box;
    t->out.box = box;
    t->out.foot = footPoint(box);
    t->out.velocity = {t->kf.statePost.at<double>(4), t->kf.statePost.at<double>(5)};
    if (t->out.state != TrackState::kDeleted && config.max_path() > 0) {
      t->path.push_back(t->out.foot);
      while (static_cast<int>(t->path.size()) > config.max_path()) t->path.pop_front();
    }
    t->out.path.assign(t->path.begin(), t->path.end());
    out.push_back(t->out);
  }
  return out;
}

// Ended tracks go; a given template whose track ended is searched for
// again.
void Tracker::Impl::forgetDeleted() {
  for (const auto& t : tracks) {
    if (t->out.state == TrackState::kDeleted && t->template_index >= 0) {
      pending_templates.push_back(t->template_index);
    }
  }
  tracks.erase(std::remove_if(tracks.begin(), tracks.end(),
                              [](const auto& t) { return t->out.state == TrackState::kDeleted; }),
               tracks.end());
}



Expected<Tracker> Tracker::create(const config::TrackerConfig& config, std::vector<cv::Mat> templates,
                                PersonSize person_size) {
  if (auto e = checkConfig(config)) return *e;
  if (config.mode() == config::MODE_TEMPLATE_ONLY) {
    if (templates.empty()) return Error{"template_images", "MODE_TEMPLATE_ONLY needs at least one template"};
    for (std::size_t i = 0; i < templates.size(); ++i) {
      const auto& t = templates[i];
      if (t.empty() || (t.type() != CV_8UC3 && t.type() != CV_8UC1) || t.cols < 4 || t.rows < 4) {
        return Error{"template_images[" + std::to_string(i) + "]", "must be an 8-bit gray or BGR image of at least 4x4"};
      }
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->person_size = std::move(person_size);
  impl->method = fromConfig(config.method());
  impl->settings.method = impl->method;
  impl->settings.scale_levels = config.scale_levels();
  impl->settings.scale_step = config.scale_step();
  impl->settings.max_template_area = config.max_template_area();
  impl->settings.scale_margin = config.scale_margin();
  impl->anchor_settings = impl->settings;
  impl->anchor_settings.scale_levels = 1;
  impl->anchor_settings.scale_step = std::sqrt(config.scale_step());
  impl->anchor_settings.scale_margin = config.scale_margin();
  impl->color_settings = ColorSettings::from(config);
  impl->appearance_size = cv::Size(config.appearance_width_px(), config.appearance_height_px());
  if (config.mode() == config::MODE_TEMPLATE_ONLY) impl->given_templates = std::move(templates);
  return Tracker(std::move(impl));
}

Tracker::Tracker(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Tracker::Tracker(Tracker&&) noexcept = default;
Tracker& Tracker::operator=(Tracker&&) noexcept = default;
Tracker::~Tracker() = default;

Tracks Tracker::update(const cv::Mat& frame, std::int64_t capture_time_ns) { return impl_->step(frame, capture_time_ns); }

const cv::Mat& Tracker::foreground() const { return impl_->detector ? impl_->detector->mask() : impl_->empty; }

std::int64_t Tracker::frames() const { return impl_->frames; }

}  // namespace panoptes::tracker
