// Double exponential smoothing prediction (LaViola 2003, "Double exponential smoothing: an
// alternative to Kalman filter-based predictive tracking"): two exponential filters in series
// whose difference extrapolates the trend. About 135x cheaper than a Kalman filter with similar
// prediction quality for human motion. The calibrator predicts marker positions with it; the
// tracker predicts joint angles and the root.
//
//   DoubleExponentialSmoother<Eigen::Vector3d> s(0.5);
//   s.Update(measured);
//   Eigen::Vector3d next = s.Predict(1);   // one frame ahead
#pragma once

namespace mocap::model {

template <typename Value>
class DoubleExponentialSmoother {
 public:
  // alpha in (0, 1): the weight of a new measurement; higher follows faster, smooths less.
  explicit DoubleExponentialSmoother(double alpha = 0.5) : alpha_(alpha) {}

  bool initialised() const { return initialised_; }
  void Reset() { initialised_ = false; }

  // Feeds a measurement (LaViola eq. 1-2): S = a x + (1-a) S, S2 = a S + (1-a) S2.
  void Update(const Value& x) {
    if (!initialised_) {
      single_ = x;
      double_ = x;
      initialised_ = true;
      return;
    }
    single_ = alpha_ * x + (1 - alpha_) * single_;
    double_ = alpha_ * single_ + (1 - alpha_) * double_;
  }

  // The value `steps` updates ahead (LaViola eq. 3):
  //   p = (2 + a t / (1-a)) S - (1 + a t / (1-a)) S2.
  Value Predict(double steps = 1) const {
    const double k = alpha_ * steps / (1 - alpha_);
    return (2 + k) * single_ - (1 + k) * double_;
  }

  // The smoothed current value (the prediction zero steps ahead).
  Value Current() const { return Predict(0); }

 private:
  double alpha_;
  bool initialised_ = false;
  Value single_{};
  Value double_{};
};

}  // namespace mocap::model
