#pragma once
// A small deterministic scene for the tracker's tests and speed benchmark:
// person-shaped blobs (body, head, stripes, each its own colour) moving
// in straight lines over a textured background, with sensor noise and
// optional static occluders drawn in front. Ground truth is each blob's
// box and the share of it not hidden by occluders or by the image border.

#include <algorithm>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace panoptes::tracker::testing {

struct Walker {
  cv::Point2d start;      // top-left of the box at frame 0, pixels
  cv::Point2d velocity;   // pixels per frame
  cv::Size2d size{24, 60};
  cv::Scalar colour{40, 40, 200};
  double growth = 1.0;    // box size factor per frame (walking towards the camera > 1)
  int first_frame = 0;    // appears at this frame
};

struct TruthBox {
  int walker = 0;
  cv::Rect2d box;
  double visibility = 1;
};

class SyntheticScene {
 public:
  explicit SyntheticScene(cv::Size size = {320, 240}, std::uint64_t seed = 7, double noise_sigma = 3.0)
      : size_(size), seed_(seed), noise_sigma_(noise_sigma) {
    cv::RNG rng(seed);
    // Texture: gray smoothed noise at two scales (mid grey, so that no
    // method is helped by the walkers being brighter) with a mild
    // low-frequency tint, like paving.
    cv::Mat coarse(size.height / 8 + 1, size.width / 8 + 1, CV_32F), fine(size, CV_32F);
    rng.fill(coarse, cv::RNG::UNIFORM, 60, 150);
    rng.fill(fine, cv::RNG::UNIFORM, -20, 20);
    cv::Mat gray;
    cv::resize(coarse, gray, size, 0, 0, cv::INTER_CUBIC);
    cv::GaussianBlur(fine, fine, cv::Size(3, 3), 0.8);
    gray += fine;
    cv::Mat tint(3, 4, CV_32FC3);
    rng.fill(tint, cv::RNG::UNIFORM, cv::Scalar::all(-15), cv::Scalar::all(15));
    cv::resize(tint, tint, size, 0, 0, cv::INTER_LINEAR);
    cv::Mat gray3;
    cv::merge(std::vector<cv::Mat>{gray, gray, gray}, gray3);
    gray3 += tint;
    gray3.convertTo(background_, CV_8UC3);
  }

  void add(const Walker& w) { walkers_.push_back(w); }
  void addOccluder(const cv::Rect& r, cv::Scalar colour = {90, 110, 100}) {
    occluders_.push_back(r);
    occluder_colours_.push_back(colour);
  }
  cv::Size size() const { return size_; }
  const cv::Mat& background() const { return background_; }

  cv::Rect2d box(const Walker& w, int frame) const {
    const double t = frame;
    const double s = std::pow(w.growth, t);
    const cv::Point2d centre = w.start + cv::Point2d(w.size.width / 2, w.size.height / 2) + w.velocity * t;
    return {centre.x - w.size.width * s / 2, centre.y - w.size.height * s / 2, w.size.width * s, w.size.height * s};
  }

  // Draws one walker's shape into `image` inside `b`.
  static void drawWalker(cv::Mat& image, const cv::Rect2d& b, const cv::Scalar& colour) {
    const cv::Point2d c(b.x + b.width / 2, b.y + b.height / 2);
    const cv::Scalar dark = colour * 0.55;
    const cv::Scalar light(std::min(255.0, colour[0] * 0.6 + 100), std::min(255.0, colour[1] * 0.6 + 100),
                           std::min(255.0, colour[2] * 0.6 + 100));
    const int head = std::max(2, static_cast<int>(b.width * 0.28));
    cv::circle(image, cv::Point(cvRound(c.x), cvRound(b.y + head)), head, light, cv::FILLED, cv::LINE_AA);
    cv::ellipse(image, cv::Point(cvRound(c.x), cvRound(b.y + b.height * 0.45)),
                cv::Size(cvRound(b.width / 2), cvRound(b.height * 0.27)), 0, 0, 360, colour, cv::FILLED, cv::LINE_AA);
    // legs
    const int leg_w = std::max(2, cvRound(b.width * 0.2));
    cv::rectangle(image, cv::Rect(cvRound(c.x - b.width * 0.35), cvRound(b.y + b.height * 0.6), leg_w,
                                  cvRound(b.height * 0.4)), dark, cv::FILLED);
    cv::rectangle(image, cv::Rect(cvRound(c.x + b.width * 0.15), cvRound(b.y + b.height * 0.6), leg_w,
                                  cvRound(b.height * 0.4)), dark, cv::FILLED);
    // stripes on the body: texture for template matching
    for (int k = 0; k < 3; ++k) {
      const double y = b.y + b.height * (0.3 + 0.09 * k);
      cv::line(image, cv::Point(cvRound(c.x - b.width * 0.35), cvRound(y)),
               cv::Point(cvRound(c.x + b.width * 0.35), cvRound(y)), k % 2 ? light : dark,
               std::max(1, cvRound(b.height * 0.03)));
    }
  }

  // Frame `frame` (BGR) and, if asked, its ground truth.
  void render(int frame, cv::Mat& out, std::vector<TruthBox>* truth = nullptr) const {
    background_.copyTo(out);
    const cv::Rect2d image(0, 0, size_.width, size_.height);
    for (std::size_t i = 0; i < walkers_.size(); ++i) {
      if (frame < walkers_[i].first_frame) continue;
      drawWalker(out, box(walkers_[i], frame - walkers_[i].first_frame), walkers_[i].colour);
    }
    for (std::size_t k = 0; k < occluders_.size(); ++k) out(occluders_[k] & cv::Rect(image)).setTo(occluder_colours_[k]);
    if (noise_sigma_ > 0) {
      cv::RNG rng(seed_ * 7919 + static_cast<std::uint64_t>(frame));
      noise_.create(size_, CV_16SC3);
      rng.fill(noise_, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(noise_sigma_));
      out.convertTo(work_, CV_16SC3);
      work_ += noise_;
      work_.convertTo(out, CV_8UC3);
    }
    if (!truth) return;
    truth->clear();
    for (std::size_t i = 0; i < walkers_.size(); ++i) {
      if (frame < walkers_[i].first_frame) continue;
      const cv::Rect2d b = box(walkers_[i], frame - walkers_[i].first_frame);
      const cv::Rect2d inside = b & image;
      if (inside.area() <= 0) continue;
      double hidden = 0;
      for (const auto& o : occluders_) hidden += (inside & cv::Rect2d(o)).area();
      truth->push_back({static_cast<int>(i), inside, std::max(0.0, (inside.area() - hidden) / b.area())});
    }
  }

 private:
  cv::Size size_;
  std::uint64_t seed_;
  double noise_sigma_;
  cv::Mat background_;
  std::vector<Walker> walkers_;
  std::vector<cv::Rect> occluders_;
  std::vector<cv::Scalar> occluder_colours_;
  mutable cv::Mat noise_, work_;
};

}  // namespace panoptes::tracker::testing
