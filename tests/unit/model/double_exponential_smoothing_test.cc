#include "services/model/double_exponential_smoothing.h"

#include <gtest/gtest.h>

namespace mocap::model {
namespace {

TEST(ModelDoubleExponentialSmoothing, PredictsALinearTrendExactly) {
  // For a ramp the two filters settle to a constant lag, and LaViola's extrapolation cancels it.
  DoubleExponentialSmoother<double> s(0.6);
  for (int t = 0; t < 200; ++t) s.Update(3.0 + 0.5 * t);
  EXPECT_NEAR(s.Predict(1), 3.0 + 0.5 * 200, 1e-9);
  EXPECT_NEAR(s.Predict(5), 3.0 + 0.5 * 204, 1e-9);
  EXPECT_NEAR(s.Current(), 3.0 + 0.5 * 199, 1e-9);
}

TEST(ModelDoubleExponentialSmoothing, ConstantStaysAndResetForgets) {
  DoubleExponentialSmoother<double> s(0.3);
  EXPECT_FALSE(s.initialised());
  s.Update(2.0);
  EXPECT_DOUBLE_EQ(s.Predict(3), 2.0);
  s.Reset();
  s.Update(-1.0);
  EXPECT_DOUBLE_EQ(s.Predict(1), -1.0);
}

}  // namespace
}  // namespace mocap::model
