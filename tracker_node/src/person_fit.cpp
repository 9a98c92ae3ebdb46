#include "person_fit.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace panoptes::tracker::detail {

PersonSizeGrid::PersonSizeGrid(const PersonSize& size, cv::Size image, int step)
    : image_(image), step_(std::max(1, step)) {
  cols_ = image.width / step_ + 1;
  rows_ = image.height / step_ + 1;
  sizes_.assign(static_cast<std::size_t>(cols_) * rows_, cv::Size2f(0, 0));
  if (!size) return;
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const auto s = size({static_cast<double>(c * step_), static_cast<double>(r * step_)});
      if (s && s->width > 0 && s->height > 0 && std::isfinite(s->width) && std::isfinite(s->height)) {
        sizes_[static_cast<std::size_t>(r) * cols_ + c] = cv::Size2f(static_cast<float>(s->width), static_cast<float>(s->height));
      }
    }
  }
}

std::optional<cv::Size2d> PersonSizeGrid::at(const cv::Point2d& foot) const {
  if (!(foot.x >= 0 && foot.y >= 0)) return std::nullopt;  // also NaN
  const int c = std::min(cols_ - 1, static_cast<int>(std::lround(foot.x / step_)));
  const int r = std::min(rows_ - 1, static_cast<int>(std::lround(foot.y / step_)));
  const cv::Size2f s = sizes_[static_cast<std::size_t>(r) * cols_ + c];
  if (s.width <= 0) return std::nullopt;
  return cv::Size2d(s.width, s.height);
}

namespace {

// Sum of an integral image over r (inside it).
inline int sum(const cv::Mat& integral, const cv::Rect& r) {
  const int* top = integral.ptr<int>(r.y);
  const int* bottom = integral.ptr<int>(r.y + r.height);
  return bottom[r.x + r.width] - bottom[r.x] - top[r.x + r.width] + top[r.x];
}

struct Candidate {
  cv::Rect box;     // the person's full box, blob-local mask pixels (may leave the blob)
  double gain = 0;  // pixels
  double fg = 0;    // foreground pixels no other box covers
  double free = 0;  // pixels of the box no other box covers
};

// The person's box at foot (blob-local mask pixels), or empty.
cv::Rect personBox(const PersonSizeGrid& grid, const cv::Rect& blob, double scale, int fx, int fy) {
  const auto s = grid.at({(blob.x + fx + 0.5) / scale, (blob.y + fy + 1) / scale});
  if (!s) return {};
  const int w = std::max(2, static_cast<int>(std::lround(s->width * scale)));
  const int h = std::max(3, static_cast<int>(std::lround(s->height * scale)));
  return {fx - w / 2, fy + 1 - h, w, h};
}

// The component's pixels (1) inside its box.
cv::Mat componentMask(const cv::Mat& labels, int label, const cv::Rect& box) {
  cv::Mat mine(box.size(), CV_8U);
  for (int y = 0; y < box.height; ++y) {
    const int* row = labels.ptr<int>(box.y + y);
    uchar* out = mine.ptr<uchar>(y);
    for (int x = 0; x < box.width; ++x) out[x] = row[box.x + x] == label ? 1 : 0;
  }
  return mine;
}

// Scores candidate boxes against a component's mask given the boxes
// already placed.
class Scorer {
 public:
  Scorer(const cv::Mat& mine, double background_cost) : mine_(mine), cost_(background_cost), inside_(0, 0, mine.cols, mine.rows) {}
  // The boxes others cover.
  void setOthers(const std::vector<cv::Rect>& others) {
    covered_.create(mine_.size(), CV_8U);
    covered_.setTo(0);
    for (const cv::Rect& o : others) covered_(o & inside_).setTo(1);
    const cv::Mat fg_free = (mine_ != 0) & (covered_ == 0);  // 255 where free foreground
    const cv::Mat bg_free = (mine_ == 0) & (covered_ == 0);  // 255 where free background
    cv::integral(fg_free / 255, fg_integral_, CV_32S);
    cv::integral(bg_free / 255, bg_integral_, CV_32S);
  }
  // Foreground pixels no other box covers, less background_cost per
  // background pixel no other box covers (pixels outside the component's
  // box count as background).
  Candidate score(const cv::Rect& r) const {
    const cv::Rect in = r & inside_;
    if (in.empty()) return {};
    const double outside = static_cast<double>(r.area() - in.area());
    const double fg = sum(fg_integral_, in), bg = sum(bg_integral_, in) + outside;
    return {r, fg - cost_ * bg, fg, fg + bg};
  }
  // The best scoring of `lattice` (an empty box when none scores).
  Candidate best(const std::vector<cv::Rect>& lattice) const {
    Candidate top;
    top.gain = -1e18;
    for (const cv::Rect& r : lattice) {
      const Candidate c = score(r);
      if (!c.box.empty() && c.gain > top.gain) top = c;
    }
    return top;
  }

 private:
  const cv::Mat& mine_;
  double cost_;
  cv::Rect inside_;
  cv::Mat covered_, fg_integral_, bg_integral_;
};

// Box fitted to the component's pixels inside it (see fitPersons).
std::vector<std::optional<cv::Rect>> fitToPixels(const cv::Mat& mine, const cv::Rect& box,
                                                 const std::vector<std::optional<cv::Rect>>& chosen) {
  const cv::Rect inside(0, 0, box.width, box.height);
  std::vector<std::optional<cv::Rect>> out(chosen.size());
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    if (!chosen[i]) continue;
    const cv::Rect& r = *chosen[i];
    const cv::Rect in = r & inside;
    const double cx = r.x + r.width / 2.0;
    int x0 = in.x + in.width, x1 = -1, y0 = in.y + in.height, y1 = -1;
    for (int y = in.y; y < in.y + in.height; ++y) {
      const uchar* row = mine.ptr<uchar>(y);
      for (int x = in.x; x < in.x + in.width; ++x) {
        if (row[x] == 0) continue;
        y0 = std::min(y0, y), y1 = std::max(y1, y);
        bool nearest = true;
        for (std::size_t j = 0; j < chosen.size() && nearest; ++j) {
          if (j == i || !chosen[j] || !chosen[j]->contains({x, y})) continue;
          const cv::Rect& o = *chosen[j];
          nearest = std::abs(x + 0.5 - cx) / r.width <= std::abs(x + 0.5 - (o.x + o.width / 2.0)) / o.width;
        }
        if (nearest) x0 = std::min(x0, x), x1 = std::max(x1, x);
      }
    }
    if (x1 < x0 || y1 < y0) continue;
    out[i] = cv::Rect(box.x + x0, box.y + y0, x1 - x0 + 1, y1 - y0 + 1);
  }
  return out;
}

}  // namespace

std::vector<std::optional<cv::Rect>> fitSeeded(const cv::Mat& labels, int label, const cv::Rect& box,
                                               const PersonSizeGrid& grid, double scale, const FitSettings& settings,
                                               const std::vector<cv::Rect>& seeds, double reach_share) {
  const cv::Mat mine = componentMask(labels, label, box);
  Scorer scorer(mine, settings.background_cost);
  // Each seed's candidates: feet on a lattice around its own foot.
  std::vector<std::vector<cv::Rect>> lattices(seeds.size());
  std::vector<cv::Rect> chosen;
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    const int fx = seeds[i].x + seeds[i].width / 2 - box.x, fy = seeds[i].y + seeds[i].height - 1 - box.y;
    const cv::Rect here = personBox(grid, box, scale, fx, fy);
    const int w = here.empty() ? std::max(2, seeds[i].width) : here.width;
    const int h = here.empty() ? std::max(3, seeds[i].height) : here.height;
    const int rx = std::max(1, static_cast<int>(reach_share * w)), ry = std::max(1, static_cast<int>(reach_share * h));
    const int sx = std::max(1, w / 8), sy = std::max(1, h / 16);
    for (int dy = -ry; dy <= ry; dy += sy) {
      for (int dx = -rx; dx <= rx; dx += sx) {
        const cv::Rect r = personBox(grid, box, scale, fx + dx, fy + dy);
        if (!r.empty()) lattices[i].push_back(r);
      }
    }
    chosen.push_back(here.empty() ? cv::Rect(seeds[i].x - box.x, seeds[i].y - box.y, w, h) : here);
  }
  std::vector<char> kept(seeds.size(), 1);
  for (int pass = 0; pass < 3; ++pass) {
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      std::vector<cv::Rect> others;
      for (std::size_t j = 0; j < seeds.size(); ++j) {
        if (j != i && kept[j]) others.push_back(chosen[j]);
      }
      scorer.setOthers(others);
      const Candidate top = scorer.best(lattices[i]);
      kept[i] = !top.box.empty() && top.fg >= settings.min_new * top.box.area() && top.gain >= settings.min_gain * top.free;
      if (kept[i]) chosen[i] = top.box;
    }
  }
  std::vector<std::optional<cv::Rect>> local(seeds.size());
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    if (kept[i]) local[i] = chosen[i];
  }
  return fitToPixels(mine, box, local);
}

std::vector<cv::Rect> fitPersons(const cv::Mat& labels, int label, const cv::Rect& box, const PersonSizeGrid& grid,
                                 double scale, const FitSettings& settings) {
  const cv::Mat mine = componentMask(labels, label, box);
  // Candidate feet: a lattice over the blob, an eighth of a person's
  // width across and a sixteenth of its height down (at the blob's bottom).
  const cv::Rect bottom_box = personBox(grid, box, scale, box.width / 2, box.height - 1);
  if (bottom_box.empty()) return {};
  const int sx = std::max(1, bottom_box.width / 8), sy = std::max(1, bottom_box.height / 16);
  std::vector<cv::Rect> lattice;
  for (int fy = box.height - 1; fy >= 0; fy -= sy) {
    for (int fx = 0; fx < box.width; fx += sx) {
      const cv::Rect r = personBox(grid, box, scale, fx, fy);
      // A person whose head would be above the blob's top by more than a
      // fifth of its height is not in it.
      if (r.empty() || r.y < -r.height / 5) continue;
      lattice.push_back(r);
    }
  }
  if (lattice.empty()) return {};

  Scorer scorer(mine, settings.background_cost);
  auto best = [&](const std::vector<cv::Rect>& others) {
    scorer.setOthers(others);
    return scorer.best(lattice);
  };
  auto enough = [&](const Candidate& c) {
    return c.fg >= settings.min_new * c.box.area() && c.gain >= settings.min_gain * c.free;
  };
  std::vector<cv::Rect> chosen;
  for (int k = 0; k < settings.max_persons; ++k) {
    const Candidate c = best(chosen);
    if (c.box.empty() || (k > 0 && !enough(c))) break;
    chosen.push_back(c.box);
  }
  // Each box moved again to its best place with the others fixed: a
  // first box the greedy step put between two people moves onto one.
  // One that then gains too little goes.
  for (int pass = 0; pass < 2 && chosen.size() > 1; ++pass) {
    for (std::size_t i = 0; i < chosen.size() && chosen.size() > 1;) {
      std::vector<cv::Rect> others = chosen;
      others.erase(others.begin() + static_cast<std::ptrdiff_t>(i));
      const Candidate c = best(others);
      if (c.box.empty() || !enough(c)) {
        chosen.erase(chosen.begin() + static_cast<std::ptrdiff_t>(i));
        continue;
      }
      chosen[i] = c.box;
      ++i;
    }
  }
  // Each box fitted to the component's pixels inside it, in mask pixels:
  // across, to those nearer its centre than any other box's that holds
  // them (relative to each box's width: people side by side part in the
  // middle of their overlap); down, to all of them (a person behind
  // another keeps the hidden part of its box).
  std::vector<cv::Rect> out;
  for (const auto& r : fitToPixels(mine, box, std::vector<std::optional<cv::Rect>>(chosen.begin(), chosen.end()))) {
    if (r) out.push_back(*r);
  }
  return out;
}

}  // namespace panoptes::tracker::detail
