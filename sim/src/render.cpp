// Rendering: the static background (ground, clutter) is ray-cast once per
// camera at build time; each frame copies it and ray-casts only the walkers
// inside their projected boxes, testing each pixel against the static depth
// (so clutter hides walkers behind it) and drawing walkers far to near.
#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "world_impl.hpp"

namespace panoptes::sim {

namespace detail {

namespace {

constexpr float kFar = FLT_MAX;
// Light direction (unit, towards the light): high, from one side.
const cv::Vec3f kLight = cv::normalize(cv::Vec3f(0.45f, -0.55f, 0.70f));

float shade(float nx, float ny, float nz) {
  const float d = nx * kLight[0] + ny * kLight[1] + nz * kLight[2];
  return 0.55f + 0.45f * std::max(0.0f, d);
}

cv::Vec3f groundColor(const config::Scenario& s, double x, double y) {
  const auto& site = s.site();
  const std::uint64_t seed = s.seed();
  const bool in_area = insideArea(site, x, y);
  // 4 cm grain shared by both surfaces.
  const auto gx = static_cast<std::int64_t>(std::floor(x / 0.04));
  const auto gy = static_cast<std::int64_t>(std::floor(y / 0.04));
  const double grain = unit(mix(seed, static_cast<std::uint64_t>(gx) * 73856093ULL,
                                static_cast<std::uint64_t>(gy) * 19349663ULL)) - 0.5;
  if (!in_area) {
    // Border line just outside the area, then grass.
    const double dx = std::max({site.area_min_x() - x, x - site.area_max_x(), 0.0});
    const double dy = std::max({site.area_min_y() - y, y - site.area_max_y(), 0.0});
    if (std::max(dx, dy) < 0.08) return {215, 220, 225};
    const double patch = unit(mix(seed, static_cast<std::uint64_t>(std::floor(x / 0.7)) + 1000003ULL,
                                  static_cast<std::uint64_t>(std::floor(y / 0.7)))) - 0.5;
    return {static_cast<float>(55 + 30 * grain + 12 * patch), static_cast<float>(115 + 40 * grain + 20 * patch),
            static_cast<float>(75 + 30 * grain + 12 * patch)};
  }
  const double tile = s.tile_m() > 0.05 ? s.tile_m() : 0.5;
  const double tx = (x - site.area_min_x()) / tile;
  const double ty = (y - site.area_min_y()) / tile;
  const double fx = tx - std::floor(tx), fy = ty - std::floor(ty);
  const double grout = 0.03 / tile;
  if (fx < grout || fy < grout) return {95, 100, 105};
  const std::uint64_t h = mix(seed, static_cast<std::uint64_t>(std::floor(tx)) + 7919ULL,
                              static_cast<std::uint64_t>(std::floor(ty)) + 104729ULL);
  const double tint = 0.85 + 0.3 * unit(h);
  cv::Vec3f base(150, 158, 165);
  if ((h >> 40) % 9 == 0) base = {95, 110, 170};   // some terracotta tiles
  if ((h >> 40) % 9 == 1) base = {120, 125, 130};  // some dark tiles
  return base * static_cast<float>(tint) + cv::Vec3f::all(static_cast<float>(28 * grain));
}

// Ray (origin o, unit direction d) against an upright oriented box; the
// entry distance and its face normal (world).
bool hitBox(const ClutterBox& b, const cv::Vec3d& o, const cv::Vec3d& d, double* s, cv::Vec3d* n) {
  const double rx = o[0] - b.centre.x, ry = o[1] - b.centre.y;
  // Into the box frame: rotate by -yaw.
  const double lo[3] = {b.cos_yaw * rx + b.sin_yaw * ry, -b.sin_yaw * rx + b.cos_yaw * ry, o[2]};
  const double ld[3] = {b.cos_yaw * d[0] + b.sin_yaw * d[1], -b.sin_yaw * d[0] + b.cos_yaw * d[1], d[2]};
  const double mn[3] = {-b.half_x, -b.half_y, 0};
  const double mx[3] = {b.half_x, b.half_y, b.height};
  double tmin = -DBL_MAX, tmax = DBL_MAX;
  int axis = -1;
  double sign = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(ld[k]) < 1e-12) {
      if (lo[k] < mn[k] || lo[k] > mx[k]) return false;
      continue;
    }
    double t0 = (mn[k] - lo[k]) / ld[k], t1 = (mx[k] - lo[k]) / ld[k];
    double sg = -1;
    if (t0 > t1) {
      std::swap(t0, t1);
      sg = 1;
    }
    if (t0 > tmin) {
      tmin = t0;
      axis = k;
      sign = sg;
    }
    tmax = std::min(tmax, t1);
  }
  if (axis < 0 || tmax < tmin || tmin <= 0) return false;
  cv::Vec3d ln(0, 0, 0);
  ln[axis] = sign;
  *n = {b.cos_yaw * ln[0] - b.sin_yaw * ln[1], b.sin_yaw * ln[0] + b.cos_yaw * ln[1], ln[2]};
  *s = tmin;
  return true;
}

}  // namespace

void buildView(const config::Scenario& s, const std::vector<ClutterBox>& clutter, CameraView* view) {
  const geometry::CameraModel& m = view->model;
  const int width = m.imageSize().width, height = m.imageSize().height;
  view->centre = m.center();
  const auto n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  view->rays.resize(n);
  view->static_depth.assign(n, kFar);
  view->background.create(height, width, CV_8UC3);
  // Every pixel's ray, through the camera model's undistortion (all pixels in one call).
  std::vector<cv::Point2d> pixels(n), normalized(n);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u)
      pixels[static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u)] = {
          static_cast<double>(u), static_cast<double>(v)};
  m.undistort(pixels, normalized);
  const cv::Matx33d rt = m.R().t();
  for (int v = 0; v < height; ++v) {
    auto* row = view->background.ptr<cv::Vec3b>(v);
    for (int u = 0; u < width; ++u) {
      const auto i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
      const cv::Point2d xn = normalized[i];
      const cv::Vec3d d = cv::normalize(rt * cv::Vec3d(xn.x, xn.y, 1.0));
      view->rays[i] = cv::Vec3f(static_cast<float>(d[0]), static_cast<float>(d[1]), static_cast<float>(d[2]));
      double best = DBL_MAX;
      cv::Vec3f color(235, 205, 170);  // sky
      if (d[2] < -1e-9) {
        best = -view->centre[2] / d[2];
        const cv::Vec3d p = view->centre + best * d;
        color = best > 80 ? cv::Vec3f(190, 185, 180) : groundColor(s, p[0], p[1]);
      }
      for (std::size_t b = 0; b < clutter.size(); ++b) {
        double sb = 0;
        cv::Vec3d nrm;
        if (!hitBox(clutter[b], view->centre, d, &sb, &nrm) || sb >= best) continue;
        best = sb;
        const cv::Vec3d p = view->centre + sb * d;
        const double grain =
            unit(mix(s.seed() + b, static_cast<std::uint64_t>(std::floor((p[0] + p[1]) / 0.05)) + 31ULL,
                     static_cast<std::uint64_t>(std::floor(p[2] / 0.05)))) - 0.5;
        color = clutter[b].color *
                    shade(static_cast<float>(nrm[0]), static_cast<float>(nrm[1]), static_cast<float>(nrm[2])) +
                cv::Vec3f::all(static_cast<float>(18 * grain));
      }
      if (best < DBL_MAX) view->static_depth[i] = static_cast<float>(best);
      row[u] = cv::Vec3b(cv::saturate_cast<uchar>(color[0]), cv::saturate_cast<uchar>(color[1]),
                         cv::saturate_cast<uchar>(color[2]));
    }
  }
}

}  // namespace detail

namespace {

using detail::WalkerTrack;
using detail::kFar;
using detail::shade;

// One walker as seen by one camera this frame.
struct Sprite {
  std::size_t walker = 0;
  double distance = 0;
  double min_u = 0, max_u = 0, min_v = 0, max_v = 0;  // unclipped projected extent
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;                 // pixel ROI, inclusive, clipped
  long hits = 0;                                      // pixels the walker covers in the image
};

// Projected extent of the walker: the box around its silhouette (rims of
// both cylinders at several heights and the head sphere). False if any part
// is behind the camera.
bool silhouette(const geometry::CameraModel& m, const WalkerShape& sh, const cv::Point2d& p, Sprite* sp) {
  constexpr int kAngles = 48;
  static const auto kCosSin = [] {
    std::array<std::pair<double, double>, kAngles> cs{};
    for (int i = 0; i < kAngles; ++i)
      cs[static_cast<std::size_t>(i)] = {std::cos(2 * CV_PI * i / kAngles), std::sin(2 * CV_PI * i / kAngles)};
    return cs;
  }();
  double mnu = DBL_MAX, mxu = -DBL_MAX, mnv = DBL_MAX, mxv = -DBL_MAX;
  bool ok = true;
  auto add = [&](double x, double y, double z) {
    const cv::Vec3d c = m.toCamera({x, y, z});
    if (c[2] < 0.05) {
      ok = false;
      return;
    }
    const cv::Point2d q = m.distort({c[0] / c[2], c[1] / c[2]});
    mnu = std::min(mnu, q.x);
    mxu = std::max(mxu, q.x);
    mnv = std::min(mnv, q.y);
    mxv = std::max(mxv, q.y);
  };
  const double leg_z[] = {0, 0.5 * sh.leg_top, sh.leg_top};
  const double torso_z[] = {sh.torso_bottom, 0.5 * (sh.torso_bottom + sh.torso_top), sh.torso_top};
  for (const auto& [c, s] : kCosSin) {
    for (double z : leg_z) add(p.x + sh.leg_r * c, p.y + sh.leg_r * s, z);
    for (double z : torso_z) add(p.x + sh.torso_r * c, p.y + sh.torso_r * s, z);
  }
  for (int lat = -6; lat <= 6; ++lat) {
    const double a = lat * CV_PI / 12.0;
    const double rz = sh.head_r * std::sin(a), rr = sh.head_r * std::cos(a);
    for (const auto& [c, s] : kCosSin) add(p.x + rr * c, p.y + rr * s, sh.head_z + rz);
  }
  if (!ok) return false;
  sp->min_u = mnu;
  sp->max_u = mxu;
  sp->min_v = mnv;
  sp->max_v = mxv;
  return true;
}

// Ray-casts one walker into its ROI. kColor: write colours into bgr.
template <bool kColor>
void drawWalker(const detail::CameraView& view, const WalkerTrack& tr, std::size_t frame, std::uint16_t id,
                Sprite* sp, cv::Mat* bgr, cv::Mat& ids) {
  const WalkerShape sh = walkerShape(tr.height_m, tr.width_m);
  const auto& pos = tr.position[frame];
  const auto& hd = tr.heading[frame];
  const float ox = static_cast<float>(view.centre[0] - pos.x);
  const float oy = static_cast<float>(view.centre[1] - pos.y);
  const float oz = static_cast<float>(view.centre[2]);
  const float hx = static_cast<float>(hd.x), hy = static_cast<float>(hd.y);
  const float leg_r2 = static_cast<float>(sh.leg_r * sh.leg_r);
  const float torso_r = static_cast<float>(sh.torso_r);
  const float torso_r2 = torso_r * torso_r;
  const float leg_top = static_cast<float>(sh.leg_top);
  const float tb = static_cast<float>(sh.torso_bottom), tt = static_cast<float>(sh.torso_top);
  const float head_r = static_cast<float>(sh.head_r), head_z = static_cast<float>(sh.head_z);
  const float head_r2 = head_r * head_r;
  const float ocz = oz - head_z;
  const float oxy2 = ox * ox + oy * oy;
  const float oc2 = oxy2 + ocz * ocz;
  const float stripe_h = 0.07f;
  const auto& look = tr.look;
  const int width = view.model.imageSize().width;
  long hits = 0;
  for (int v = sp->y0; v <= sp->y1; ++v) {
    const cv::Vec3f* ray = view.rays.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
    const float* depth = view.static_depth.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
    std::uint16_t* idrow = ids.ptr<std::uint16_t>(v);
    cv::Vec3b* out = kColor ? bgr->ptr<cv::Vec3b>(v) : nullptr;
    for (int u = sp->x0; u <= sp->x1; ++u) {
      const float dx = ray[u][0], dy = ray[u][1], dz = ray[u][2];
      const float a = dx * dx + dy * dy;
      const float b = ox * dx + oy * dy;  // half of the quadratic's b
      float best = kFar;
      int part = 0;  // 1 legs, 2 torso side, 3 torso cap, 4 head
      if (a > 1e-12f) {
        float disc = b * b - a * (oxy2 - leg_r2);
        if (disc >= 0) {
          const float s = (-b - std::sqrt(disc)) / a;
          const float z = oz + s * dz;
          if (s > 0 && z >= 0 && z <= leg_top) {
            best = s;
            part = 1;
          }
        }
        disc = b * b - a * (oxy2 - torso_r2);
        if (disc >= 0) {
          const float s = (-b - std::sqrt(disc)) / a;
          const float z = oz + s * dz;
          if (s > 0 && z >= tb && z <= tt) {
            if (s < best) {
              best = s;
              part = 2;
            }
          } else if (z > tt && dz < 0) {
            const float sc = (tt - oz) / dz;
            const float cx = ox + sc * dx, cy = oy + sc * dy;
            if (sc > 0 && cx * cx + cy * cy <= torso_r2 && sc < best) {
              best = sc;
              part = 3;
            }
          }
        }
      }
      {
        const float hb = ox * dx + oy * dy + ocz * dz;
        const float disc = hb * hb - (oc2 - head_r2);
        if (disc >= 0) {
          const float s = -hb - std::sqrt(disc);
          if (s > 0 && s < best) {
            best = s;
            part = 4;
          }
        }
      }
      if (part == 0) continue;
      ++hits;
      if (!(best < depth[u])) continue;
      idrow[u] = id;
      if constexpr (kColor) {
        const float px = ox + best * dx, py = oy + best * dy, pz = oz + best * dz;
        cv::Vec3f c;
        if (part == 1) {
          const float r = std::sqrt(leg_r2);
          const float lat = (-hy * px + hx * py) / r;
          c = look.trousers * shade(px / r, py / r, 0);
          if (std::abs(lat) < 0.08f && pz < 0.9f * leg_top) c *= 0.55f;  // the gap between the legs
        } else if (part == 2 || part == 3) {
          bool stripe = false;
          if (look.pattern != detail::Pattern::kPlain) {
            const bool h_on = (static_cast<int>(pz / stripe_h) & 1) != 0;
            bool v_on = false;
            if (look.pattern != detail::Pattern::kHStripes) {
              const float ang = std::atan2(-hy * px + hx * py, hx * px + hy * py);
              v_on = (static_cast<int>(std::floor((ang + 3.14159265f) * (6.0f / 3.14159265f))) & 1) != 0;
            }
            stripe = look.pattern == detail::Pattern::kHStripes ? h_on
                     : look.pattern == detail::Pattern::kVStripes ? v_on
                                                                  : (h_on != v_on);
          }
          const cv::Vec3f& base = stripe ? look.stripe : look.shirt;
          c = part == 2 ? base * shade(px / torso_r, py / torso_r, 0) : base * shade(0, 0, 1);
        } else {
          const float nx = px / head_r, ny = py / head_r, nz = (pz - head_z) / head_r;
          const bool hair = nz > 0.3f || (hx * nx + hy * ny) < -0.2f;
          c = (hair ? look.hair : look.skin) * shade(nx, ny, nz);
        }
        out[u] = cv::Vec3b(cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]),
                           cv::saturate_cast<uchar>(c[2]));
      }
    }
  }
  sp->hits = hits;
}

// Smears one walker along its image motion during the exposure.
void motionBlur(const geometry::CameraModel& m, const WalkerTrack& tr, std::size_t frame, std::uint16_t id,
                double exposure, const cv::Mat& ids, cv::Mat* bgr, const Sprite& sp) {
  const auto& p = tr.position[frame];
  const auto& vel = tr.velocity[frame];
  const double z = 0.5 * tr.height_m;
  const cv::Point3d a(p.x - 0.5 * exposure * vel.x, p.y - 0.5 * exposure * vel.y, z);
  const cv::Point3d b(p.x + 0.5 * exposure * vel.x, p.y + 0.5 * exposure * vel.y, z);
  const auto pa = m.project(a), pb = m.project(b);
  if (!pa || !pb) return;
  const cv::Point2d d = *pb - *pa;
  const double len = cv::norm(d);
  if (len < 1.0) return;
  const int k = (static_cast<int>(std::ceil(len)) | 1);
  const int pad = k / 2 + 1;
  const cv::Rect roi = cv::Rect(sp.x0 - pad, sp.y0 - pad, sp.x1 - sp.x0 + 1 + 2 * pad, sp.y1 - sp.y0 + 1 + 2 * pad) &
                       cv::Rect(cv::Point(0, 0), m.imageSize());
  if (roi.empty()) return;
  cv::Mat kernel = cv::Mat::zeros(k, k, CV_32F);
  const cv::Point2d c(k / 2, k / 2);
  cv::line(kernel, c - 0.5 * d, c + 0.5 * d, cv::Scalar(1.0), 1, cv::LINE_AA);
  kernel /= cv::sum(kernel)[0];
  cv::Mat mask = ids(roi) == id;
  cv::Mat spread;
  cv::dilate(mask, spread, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  cv::Mat blurred;
  cv::filter2D((*bgr)(roi), blurred, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  blurred.copyTo((*bgr)(roi), spread);
}

void addNoise(double sigma, std::uint64_t seed, cv::Mat* bgr) {
  // Triangular noise (sum of two uniform bytes) scaled to `sigma`.
  std::array<std::int16_t, 511> table{};
  const double scale = sigma / std::sqrt(2.0 * (256.0 * 256.0 - 1.0) / 12.0);
  for (int i = 0; i < 511; ++i)
    table[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(std::lround((i - 255) * scale));
  std::uint64_t x = detail::mix(seed) | 1;
  for (int v = 0; v < bgr->rows; ++v) {
    uchar* p = bgr->ptr<uchar>(v);
    const int n = bgr->cols * bgr->channels();
    for (int i = 0; i < n; i += 2) {
      x ^= x >> 12;
      x ^= x << 25;
      x ^= x >> 27;
      const std::uint64_t r = x * 0x2545F4914F6CDD1DULL;
      const int n0 = table[((r >> 8) & 0xff) + ((r >> 16) & 0xff)];
      const int n1 = table[((r >> 24) & 0xff) + ((r >> 32) & 0xff)];
      p[i] = cv::saturate_cast<uchar>(p[i] + n0);
      if (i + 1 < n) p[i + 1] = cv::saturate_cast<uchar>(p[i + 1] + n1);
    }
  }
}

}  // namespace

void World::Impl::rasterize(std::size_t camera, int frame, cv::Mat* bgr, cv::Mat* ids,
                            std::vector<GroundTruthBox>* boxes) const {
  const detail::CameraView& view = views.at(camera);
  const geometry::CameraModel& m = view.model;
  const int width = m.imageSize().width, height = m.imageSize().height;
  if (bgr != nullptr) view.background.copyTo(*bgr);
  if (boxes != nullptr) boxes->clear();
  thread_local cv::Mat scratch_ids;
  thread_local std::vector<Sprite> sprites;
  cv::Mat& idm = ids != nullptr ? *ids : scratch_ids;
  idm.create(height, width, CV_16UC1);
  idm.setTo(0);
  sprites.clear();
  if (frame < 0 || frame >= frames) return;
  const auto f = static_cast<std::size_t>(frame);

  for (std::size_t w = 0; w < tracks.size(); ++w) {
    const WalkerTrack& tr = tracks[w];
    if (!tr.active[f]) continue;
    Sprite sp;
    sp.walker = w;
    if (!silhouette(m, walkerShape(tr.height_m, tr.width_m), tr.position[f], &sp)) continue;
    if (sp.max_u < 0 || sp.min_u > width - 1 || sp.max_v < 0 || sp.min_v > height - 1) continue;
    sp.x0 = std::max(0, static_cast<int>(std::floor(sp.min_u)));
    sp.x1 = std::min(width - 1, static_cast<int>(std::ceil(sp.max_u)));
    sp.y0 = std::max(0, static_cast<int>(std::floor(sp.min_v)));
    sp.y1 = std::min(height - 1, static_cast<int>(std::ceil(sp.max_v)));
    const cv::Vec3d mid(tr.position[f].x, tr.position[f].y, 0.5 * tr.height_m);
    sp.distance = cv::norm(mid - view.centre);
    sprites.push_back(sp);
  }
  std::sort(sprites.begin(), sprites.end(),
            [](const Sprite& a, const Sprite& b) { return a.distance > b.distance; });
  for (auto& sp : sprites) {
    const auto id = static_cast<std::uint16_t>(sp.walker + 1);
    if (bgr != nullptr)
      drawWalker<true>(view, tracks[sp.walker], f, id, &sp, bgr, idm);
    else
      drawWalker<false>(view, tracks[sp.walker], f, id, &sp, nullptr, idm);
  }

  if (boxes != nullptr) {
    std::sort(sprites.begin(), sprites.end(), [](const Sprite& a, const Sprite& b) { return a.walker < b.walker; });
    for (const auto& sp : sprites) {
      const auto id = static_cast<std::uint16_t>(sp.walker + 1);
      long visible = 0;
      for (int v = sp.y0; v <= sp.y1; ++v) {
        const std::uint16_t* row = idm.ptr<std::uint16_t>(v);
        for (int u = sp.x0; u <= sp.x1; ++u) visible += row[u] == id ? 1 : 0;
      }
      GroundTruthBox box;
      box.walker_id = tracks[sp.walker].id;
      const double x0 = std::clamp(sp.min_u, 0.0, width - 1.0), x1 = std::clamp(sp.max_u, 0.0, width - 1.0);
      const double y0 = std::clamp(sp.min_v, 0.0, height - 1.0), y1 = std::clamp(sp.max_v, 0.0, height - 1.0);
      box.x = x0;
      box.y = y0;
      box.w = x1 - x0;
      box.h = y1 - y0;
      if (box.w <= 0 || box.h <= 0) continue;
      const double full = (sp.max_u - sp.min_u) * (sp.max_v - sp.min_v);
      const double in_image = full > 0 ? box.w * box.h / full : 0.0;
      box.visibility = sp.hits > 0 ? std::clamp(static_cast<double>(visible) / sp.hits * in_image, 0.0, 1.0) : 0.0;
      boxes->push_back(box);
    }
  }

  if (bgr == nullptr) return;
  if (exposure_s > 0)
    for (const auto& sp : sprites)
      motionBlur(m, tracks[sp.walker], f, static_cast<std::uint16_t>(sp.walker + 1), exposure_s, idm, bgr, sp);
  const double gain = gainAt(frame / fps);
  if (std::abs(gain - 1.0) > 1e-9) bgr->convertTo(*bgr, -1, gain, 0);
  if (noise_sigma > 0)
    addNoise(noise_sigma, detail::mix(scenario.seed(), camera + 1, static_cast<std::uint64_t>(frame)), bgr);
}

}  // namespace panoptes::sim
