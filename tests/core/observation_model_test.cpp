#include "core/observation_model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rttloc::core {
namespace {

double IntegrateOverY(const ObservationModel& model, double x_m, double y_max_m) {
  const double step = 0.005;
  double sum = 0.0;
  for (double y = -50.0; y < y_max_m; y += step) sum += model.Density(y + 0.5 * step, x_m) * step;
  return sum;
}

TEST(OneSidedModelTest, MeanAndSigmaFollowHornEquations2And3) {
  const OneSidedModelParams params;
  // At x_m = 30 m the paper's mean ratio peaks: mu/x = 1 + A/e = 1.82.
  const double x = 5.5 + 1.0 / 0.043;
  EXPECT_NEAR(OneSidedMean(params, x) / x, 1.0 + 2.23 / std::exp(1.0), 1e-12);
  EXPECT_NEAR(OneSidedMean(params, 30.0) / 30.0, 1.82, 0.01);
  const double dx = 40.0 - 5.5;
  EXPECT_NEAR(OneSidedSigma(params, 40.0), (4.0 + 0.55 * dx) * std::exp(-0.015 * dx), 1e-12);
  EXPECT_DOUBLE_EQ(OneSidedSigma(params, 5.5), 4.0);
}

TEST(OneSidedModelTest, BelowClosestApproachTheMeanRatioIsOneAndContinuous) {
  const OneSidedModelParams params;
  EXPECT_DOUBLE_EQ(OneSidedMean(params, 3.0), 3.0);
  EXPECT_DOUBLE_EQ(OneSidedSigma(params, 3.0), 4.0);
  EXPECT_NEAR(OneSidedMean(params, 5.5 + 1e-9), 5.5, 1e-6);
  EXPECT_NEAR(OneSidedSigma(params, 5.5 + 1e-9), 4.0, 1e-6);
}

TEST(OneSidedModelTest, DensityIsTheGaussianOfEquation4PlusTheFloor) {
  OneSidedModelParams params;
  params.outliers = {0.05, 250.0};
  const OneSidedModel model(params);
  const double x = 20.0, y = 31.0;
  const double mu = OneSidedMean(params, x), sigma = OneSidedSigma(params, x);
  const double gaussian =
      std::exp(-0.5 * std::pow((y - mu) / sigma, 2)) / (std::sqrt(2.0 * M_PI) * sigma);
  EXPECT_NEAR(model.Density(y, x), 0.95 * gaussian + 0.05 / 250.0, 1e-15);
  EXPECT_NEAR(model.Density(1e6, x), 0.05 / 250.0, 1e-15);
}

TEST(OneSidedModelTest, DensityIntegratesToOneOverTheOutlierSpan) {
  OneSidedModelParams params;
  params.outliers = {0.0, 200.0};
  const OneSidedModel model(params);
  for (double x : {2.0, 10.0, 30.0, 80.0}) EXPECT_NEAR(IntegrateOverY(model, x, 400.0), 1.0, 1e-3);
}

TEST(TwoSidedModelTest, ShapeIsFlatTopWithSlowRightTail) {
  TwoSidedModelParams params;
  params.ratio_left = 1.0;
  params.width_left = 0.01;
  params.ratio_right = 1.2;
  params.width_right = 0.03;
  const TwoSidedRatioModel model(params);
  const double top = model.Shape(1.1);
  EXPECT_NEAR(model.Shape(1.04) / top, 1.0, 0.1);  // 4 and 3 widths inside the shoulders
  EXPECT_NEAR(model.Shape(1.11) / top, 1.0, 0.1);
  // 0.1 beyond each shoulder: about e^-10 on the left, e^-3.3 on the right.
  EXPECT_NEAR(model.Shape(0.9) / std::exp(-10.0), 1.0, 1e-3);
  EXPECT_NEAR(model.Shape(1.3) / std::exp(-0.1 / 0.03), 1.0, 0.05);
}

TEST(TwoSidedModelTest, DensityIntegratesToOne) {
  TwoSidedModelParams params;
  params.outliers = {0.0, 200.0};
  const TwoSidedRatioModel model(params);
  for (double x : {0.0, 0.5, 3.0, 12.0, 40.0}) {
    EXPECT_NEAR(IntegrateOverY(model, x, 200.0), 1.0, 2e-3) << x;
  }
}

TEST(TwoSidedModelTest, DensityPeaksNearTheFlatTopTimesDistance) {
  TwoSidedModelParams params;
  params.soft_m = 0.0;
  const TwoSidedRatioModel model(params);
  const double x = 10.0;
  double best_y = 0.0, best = 0.0;
  for (double y = 5.0; y < 20.0; y += 0.01) {
    if (model.Density(y, x) > best) best = model.Density(y, x), best_y = y;
  }
  EXPECT_GT(best_y, params.ratio_left * x - 0.2);
  EXPECT_LT(best_y, params.ratio_right * x + 0.2);
}

TEST(ModelParamsTest, ValidateRejectsNonsense) {
  OneSidedModelParams one;
  EXPECT_TRUE(one.Validate().has_value());
  one.sigma0_m = 0.0;
  EXPECT_FALSE(one.Validate().has_value());
  TwoSidedModelParams two;
  EXPECT_TRUE(two.Validate().has_value());
  two.ratio_right = 0.5;
  EXPECT_FALSE(two.Validate().has_value());
  two = {};
  two.outliers.weight = 1.0;
  EXPECT_FALSE(two.Validate().has_value());
}

}  // namespace
}  // namespace rttloc::core
