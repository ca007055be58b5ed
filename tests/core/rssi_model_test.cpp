#include "core/rssi_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace rttloc::core {
namespace {

// The header's equation written out again, independently of the implementation.
double ClosedForm(double level, double d, double p0, double n, double sd, double w, double span) {
  const double mu = p0 - 10.0 * n * std::log10(std::max(d, 1.0));
  const double z = (level - mu) / sd;
  return (1.0 - w) * std::exp(-0.5 * z * z) / (sd * std::sqrt(2.0 * std::numbers::pi)) + w / span;
}

TEST(RssiModelTest, DensityIsTheLogDistanceGaussianWithItsFloor) {
  RssiModelParams params;
  params.exponent = 2.7;
  params.shadow_sd_db = 6.0;
  params.outlier_weight = 0.04;
  params.outlier_span_db = 90.0;
  const RssiModel model(params);
  for (double d : {0.2, 1.0, 3.0, 12.5, 60.0}) {
    for (double level : {-95.0, -70.0, -52.0, -30.0}) {
      EXPECT_NEAR(model.Density(level, d, -35.0), ClosedForm(level, d, -35.0, 2.7, 6.0, 0.04, 90.0),
                  1e-12)
          << "d " << d << " level " << level;
      // A P0 uncertain by 4 dB widens the Gaussian to sqrt(6^2 + 4^2) dB.
      EXPECT_NEAR(model.Density(level, d, -35.0, 4.0),
                  ClosedForm(level, d, -35.0, 2.7, std::sqrt(52.0), 0.04, 90.0), 1e-12);
      // Given the mean level instead of the distance, the same density.
      EXPECT_NEAR(model.DensityAroundMean(level, RssiMeanDbm(-35.0, 2.7, d)),
                  ClosedForm(level, d, -35.0, 2.7, 6.0, 0.04, 90.0), 1e-12);
    }
  }
  // The mean is at P0 - 10 n log10(d); below 1 m the level is that of 1 m.
  EXPECT_DOUBLE_EQ(RssiMeanDbm(-35.0, 2.7, 10.0), -62.0);
  EXPECT_DOUBLE_EQ(RssiMeanDbm(-35.0, 2.7, 0.3), -35.0);
}

TEST(RssiModelTest, GaussianPartIntegratesToOneMinusTheOutlierWeight) {
  const RssiModel model(RssiModelParams{});
  double integral = 0.0;
  const double step = 0.01;
  for (double level = -250.0; level < 150.0; level += step) {
    integral += (model.Density(level, 20.0, -40.0) - 0.05 / 100.0) * step;
  }
  EXPECT_NEAR(integral, 0.95, 1e-6);
}

TEST(RssiModelTest, RateVectorPeaksWhereTheLevelIsExpectedAndIsTempered) {
  const RssiModel model(RssiModelParams{});  // P0 -46.7 dBm at 5 GHz, n = 3
  const double level = RssiMeanDbm(-46.7, 3.0, 15.0);
  const RateVector rate =
      BuildRssiRateVector(model, level, -46.7, 0.0, Eigen::Vector3d::Zero(), 40.0, 0.1, 1.0);
  size_t best = 0;
  for (size_t k = 0; k < rate.values.size(); ++k) {
    if (rate.values[k] > rate.values[best]) best = k;
  }
  EXPECT_NEAR(static_cast<double>(best) * 0.1, 15.0, 0.11);
  EXPECT_FLOAT_EQ(rate.values[best], 1.0f);
  // Relative to the peak the table is the density ratio, here at 30 m (9 dB weaker, 1.3 sd).
  const double ratio = model.Density(level, 30.0, -46.7) / model.Density(level, 15.0, -46.7);
  EXPECT_NEAR(rate.At(30.0), ratio, 1e-4);
  const RateVector tempered =
      BuildRssiRateVector(model, level, -46.7, 0.0, Eigen::Vector3d::Zero(), 40.0, 0.1, 0.3);
  EXPECT_NEAR(tempered.At(30.0), std::pow(ratio, 0.3), 1e-4);
}

TEST(RssiModelTest, ParametersAreValidated) {
  RssiModelParams params;
  EXPECT_TRUE(params.Validate().has_value());
  params.exponent = 0.5;
  EXPECT_FALSE(params.Validate().has_value());
  params = {};
  params.shadow_sd_db = 0.0;
  EXPECT_FALSE(params.Validate().has_value());
  params = {};
  params.outlier_weight = 1.0;
  EXPECT_FALSE(params.Validate().has_value());
}

}  // namespace
}  // namespace rttloc::core
