#include "core/sim/range_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/observation_model.h"

namespace rttloc::core {
namespace {

TEST(SimRangeModelTest, PaperCurvesHaveTheFittedShape) {
  const OneSidedRangeParams params;
  // Eq. 2's mean ratio peaks at 1.82 at x_m = x0 + 1/alpha = 28.8 m (the paper: "near 30 m").
  double best_ratio = 0.0, best_x = 0.0;
  for (double x = 6.0; x < 150.0; x += 0.1) {
    const double ratio = PaperOneSidedMeanM(params, x) / x;
    if (ratio > best_ratio) {
      best_ratio = ratio;
      best_x = x;
    }
  }
  EXPECT_NEAR(best_ratio, 1.0 + 2.23 / std::exp(1.0), 1e-4);
  EXPECT_NEAR(best_ratio, 1.82, 0.005);
  EXPECT_NEAR(best_x, 5.5 + 1.0 / 0.043, 0.1);
  // Eq. 3 at 30 m: (4 + 0.55 * 24.5) e^{-0.015 * 24.5}.
  EXPECT_NEAR(PaperOneSidedSdM(params, 30.0), 17.475 * std::exp(-0.3675), 1e-9);
  EXPECT_DOUBLE_EQ(PaperOneSidedMeanM(params, 5.0), 5.0);
  EXPECT_DOUBLE_EQ(PaperOneSidedSdM(params, 5.0), 4.0);
}

TEST(SimRangeModelTest, SimulatedMeanAndSdEqualEq2And3AwayFromTheAp) {
  const OneSidedRangeParams params;
  for (double x : {11.0, 15.0, 20.0, 30.0, 50.0, 80.0, 120.0, 180.0}) {
    EXPECT_NEAR(SimOneSidedMeanM(params, x) / PaperOneSidedMeanM(params, x), 1.0, 1e-9) << x;
    EXPECT_NEAR(SimOneSidedSdM(params, x, params.budget_noise_sd_m) / PaperOneSidedSdM(params, x),
                1.0, 1e-6)
        << x;
  }
}

TEST(SimRangeModelTest, NearTheApTheMeanIsFlooredAndTheSdCapped) {
  const OneSidedRangeParams params;
  // At x0 eq. 2 says a mean ratio of 1; the simulation keeps a 10% excess.
  EXPECT_NEAR(SimOneSidedMeanM(params, 5.5) / 5.5, 1.10, 1e-9);
  // At 8 m the mean follows eq. 2 but the sd stays below eq. 3's 5.2 m.
  EXPECT_NEAR(SimOneSidedMeanM(params, 8.0), PaperOneSidedMeanM(params, 8.0), 1e-9);
  const double sd_8 = SimOneSidedSdM(params, 8.0, params.budget_noise_sd_m);
  EXPECT_LT(sd_8, PaperOneSidedSdM(params, 8.0) - 1.0);
  EXPECT_GT(sd_8, 2.0);
  const ExcessMarginal marginal = OneSidedExcess(params, 8.0);
  EXPECT_NEAR(marginal.Sd() / (marginal.Mean() - marginal.shift), params.max_excess_cv, 1e-9);
}

TEST(SimRangeModelTest, ExcessIsRightSkewedAndNeverBelowItsFloor) {
  const OneSidedRangeParams params;
  for (double x : {6.0, 20.0, 60.0, 120.0}) {
    const ExcessMarginal marginal = OneSidedExcess(params, x);
    EXPECT_DOUBLE_EQ(marginal.shift, params.min_ratio - 1.0);
    EXPECT_GE(marginal.At(-8.0), marginal.shift);
    // Median below mean: a right tail.
    EXPECT_LT(marginal.At(0.0), marginal.Mean()) << x;
    EXPECT_GT(marginal.At(2.0) - marginal.At(0.0), marginal.At(0.0) - marginal.At(-2.0)) << x;
  }
  // At 30 m, where the paper's ratios are widest, 1 in 40 exceeds 2.5.
  EXPECT_GT(1.0 + OneSidedExcess(params, 30.0).At(1.96), 2.5);
}

TEST(SimRangeModelTest, TwoSidedRatiosAreMostlyWithin1p07And1p17WithASlowRightTail) {
  const TwoSidedRatioSampler sampler;
  int inside = 0, n = 0;
  std::vector<double> ratios;
  for (double u = 0.0005; u < 1.0; u += 0.001) {
    // z with Phi(z) = u, by bisection.
    double lo = -8, hi = 8;
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      (StandardNormalCdf(mid) < u ? lo : hi) = mid;
    }
    const double ratio = sampler.Ratio(0.5 * (lo + hi));
    ratios.push_back(ratio);
    inside += ratio >= 1.07 && ratio <= 1.17;
    ++n;
  }
  const double fraction = static_cast<double>(inside) / n;
  EXPECT_GT(fraction, 0.75);
  EXPECT_LT(fraction, 0.95);
  EXPECT_NEAR(ratios[n / 2], 1.12, 0.01);
  EXPECT_GT(ratios[n - 10] - 1.17, 2.0 * (1.07 - ratios[9]));
  for (size_t i = 1; i < ratios.size(); ++i) EXPECT_GE(ratios[i], ratios[i - 1]);
}

TEST(SimRangeModelTest, AttemptNoiseFallsWithBandwidth) {
  EXPECT_DOUBLE_EQ(AttemptNoiseSdM(20), 2.0);
  EXPECT_GT(AttemptNoiseSdM(20), AttemptNoiseSdM(40));
  EXPECT_GT(AttemptNoiseSdM(40), AttemptNoiseSdM(80));
  // Two attempts at 20 MHz: about 1.4 m, inside the "1-2 m" the brief asks for.
  EXPECT_NEAR(AttemptNoiseSdM(20) / std::sqrt(2.0), 1.41, 0.01);
}

}  // namespace
}  // namespace rttloc::core
