#include "core/rate_vector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace rttloc::core {
namespace {

TEST(RateVectorTest, EntriesAreTheModelDensityScaledToAPeakOfOne) {
  const OneSidedModel model{OneSidedModelParams{}};
  const double y = 23.0, step = 0.25;
  const RateVector rate = BuildRateVector(model, y, {1, 2, 3}, 50.0, step);
  ASSERT_GE(rate.values.size(), 202u);  // reaches one step past 50 m
  double peak = 0.0;
  for (size_t k = 0; k < rate.values.size(); ++k) peak = std::max(peak, model.Density(y, k * step));
  for (size_t k = 0; k < rate.values.size(); k += 17) {
    EXPECT_NEAR(rate.values[k], model.Density(y, k * step) / peak, 1e-6) << k;
  }
  EXPECT_FLOAT_EQ(*std::max_element(rate.values.begin(), rate.values.end()), 1.0f);
  EXPECT_EQ(rate.ap_position_m, Eigen::Vector3d(1, 2, 3));
}

TEST(RateVectorTest, TwoSidedTabulationMatchesTheClosedForm) {
  const TwoSidedRatioModel model{TwoSidedModelParams{}};
  const double y = 7.3, step = 0.05;
  const RateVector rate = BuildRateVector(model, y, {0, 0, 0}, 30.0, step);
  double peak = 0.0;
  for (size_t k = 0; k < rate.values.size(); ++k) peak = std::max(peak, model.Density(y, k * step));
  for (size_t k = 0; k < rate.values.size(); ++k) {
    EXPECT_NEAR(rate.values[k], model.Density(y, k * step) / peak, 1e-6) << k;
  }
}

TEST(RateVectorTest, AtInterpolatesLinearlyAndClampsPastTheEnd) {
  RateVector rate;
  rate.step_m = 0.5;
  rate.values = {0.0f, 1.0f, 0.5f};
  EXPECT_FLOAT_EQ(rate.At(0.0), 0.0f);
  EXPECT_FLOAT_EQ(rate.At(0.25), 0.5f);
  EXPECT_FLOAT_EQ(rate.At(0.5), 1.0f);
  EXPECT_FLOAT_EQ(rate.At(0.625), 0.875f);
  EXPECT_FLOAT_EQ(rate.At(1.0), 0.5f);
  EXPECT_FLOAT_EQ(rate.At(9.0), 0.5f);
}

}  // namespace
}  // namespace rttloc::core
