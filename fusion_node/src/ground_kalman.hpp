#pragma once
// Constant-velocity Kalman filter on the ground plane: state (x, y, vx, vy)
// in metres and m/s, white-acceleration process noise.

#include <opencv2/core.hpp>

namespace panoptes::fusion::detail {

class GroundKalman {
 public:
  // Starts at `z` (covariance R) at rest, with speed uncertainty speed_sigma (m/s).
  void init(const cv::Vec2d& z, const cv::Matx22d& R, double speed_sigma) {
    x_ = {z[0], z[1], 0, 0};
    P_ = cv::Matx44d::zeros();
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) P_(i, j) = R(i, j);
    P_(2, 2) = P_(3, 3) = speed_sigma * speed_sigma;
  }

  void predict(double dt, double accel_sigma) {
    if (!(dt > 0)) return;
    cv::Matx44d F = cv::Matx44d::eye();
    F(0, 2) = F(1, 3) = dt;
    const double q = accel_sigma * accel_sigma;
    const double a = q * dt * dt * dt * dt / 4, b = q * dt * dt * dt / 2, c = q * dt * dt;
    cv::Matx44d Q = cv::Matx44d::zeros();
    Q(0, 0) = Q(1, 1) = a;
    Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = b;
    Q(2, 2) = Q(3, 3) = c;
    x_ = F * x_;
    P_ = F * P_ * F.t() + Q;
  }

  void update(const cv::Vec2d& z, const cv::Matx22d& R) {
    const cv::Matx<double, 2, 4> H(1, 0, 0, 0, 0, 1, 0, 0);
    const cv::Vec2d innovation = z - H * x_;
    const cv::Matx22d S = H * P_ * H.t() + R;
    const cv::Matx<double, 4, 2> K = P_ * H.t() * S.inv();
    x_ += K * innovation;
    const cv::Matx44d I_KH = cv::Matx44d::eye() - K * H;
    // Joseph form: stays symmetric positive definite.
    P_ = I_KH * P_ * I_KH.t() + K * R * K.t();
  }

  cv::Vec2d position() const { return {x_[0], x_[1]}; }
  cv::Vec2d velocity() const { return {x_[2], x_[3]}; }
  cv::Matx22d positionCovariance() const { return {P_(0, 0), P_(0, 1), P_(1, 0), P_(1, 1)}; }
  cv::Matx22d velocityCovariance() const { return {P_(2, 2), P_(2, 3), P_(3, 2), P_(3, 3)}; }

 private:
  cv::Vec4d x_;
  cv::Matx44d P_;
};

}  // namespace panoptes::fusion::detail
