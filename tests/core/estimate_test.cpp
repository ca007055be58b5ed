#include "core/estimate.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::OpenSite;

void SetMass(GridPosterior& posterior, std::initializer_list<std::pair<size_t, float>> cells) {
  auto values = posterior.mutable_values();
  std::fill(values.begin(), values.end(), 0.0f);
  for (const auto& [index, mass] : cells) values[index] = mass;
}

TEST(EstimateTest, PointMassGivesItsCellCentreAndTheCellAccuracy) {
  auto map = GridMap::Build(OpenSite(10.0, 10.0), GridOptions{});
  GridPosterior posterior(*map);
  SetMass(posterior, {{map->Index(0, 7, 3), 1.0f}});
  Estimator estimator;
  const Estimate estimate = estimator.Compute(posterior);
  EXPECT_NEAR(estimate.mean_m.x(), 1.75, 1e-9);
  EXPECT_NEAR(estimate.mean_m.y(), 3.75, 1e-9);
  EXPECT_EQ(estimate.mode_m, Eigen::Vector2d(1.75, 3.75));
  EXPECT_NEAR(estimate.covariance_m2.norm(), 0.0, 1e-9);
  EXPECT_NEAR(estimate.accuracy_m, 0.465 * 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(estimate.z_m, 1.2);
}

TEST(EstimateTest, TwoMassesGiveTheWeightedMeanAndExactCovariance) {
  auto map = GridMap::Build(OpenSite(10.0, 10.0), GridOptions{});
  GridPosterior posterior(*map);
  // 0.75 at (1.25, 1.25), 0.25 at (5.25, 4.25).
  SetMass(posterior, {{map->Index(0, 2, 2), 0.75f}, {map->Index(0, 8, 10), 0.25f}});
  Estimator estimator;
  const Estimate estimate = estimator.Compute(posterior);
  EXPECT_NEAR(estimate.mean_m.x(), 0.75 * 1.25 + 0.25 * 5.25, 1e-6);
  EXPECT_NEAR(estimate.mean_m.y(), 0.75 * 1.25 + 0.25 * 4.25, 1e-6);
  EXPECT_EQ(estimate.mode_m, Eigen::Vector2d(1.25, 1.25));
  // Two points: var = w1 w2 d^2 per axis, cov = w1 w2 dx dy.
  const double w = 0.75 * 0.25;
  EXPECT_NEAR(estimate.covariance_m2(0, 0), w * 16.0, 1e-5);
  EXPECT_NEAR(estimate.covariance_m2(1, 1), w * 9.0, 1e-5);
  EXPECT_NEAR(estimate.covariance_m2(0, 1), w * 12.0, 1e-5);
  // The 0.75 cell, 1.25 m from the mean, already holds 68%: the radius is within its histogram bin
  // (cell / 8 wide).
  EXPECT_GE(estimate.accuracy_m, 1.25);
  EXPECT_LE(estimate.accuracy_m, 1.25 + 0.5 / 8);
}

TEST(EstimateTest, UniformDiskHasTheSquareRootOf068TimesItsRadius) {
  auto map = GridMap::Build(OpenSite(60.0, 60.0), GridOptions{});
  GridPosterior posterior(*map);
  auto values = posterior.mutable_values();
  const double radius = 20.0;
  for (int iy = 0; iy < map->ny(); ++iy) {
    for (int ix = 0; ix < map->nx(); ++ix) {
      const bool inside = std::hypot(map->CellX(ix) - 30.0, map->CellY(iy) - 30.0) < radius;
      values[map->Index(0, iy, ix)] = inside ? 1.0f : 0.0f;
    }
  }
  Estimator estimator;
  const Estimate estimate = estimator.Compute(posterior);
  EXPECT_NEAR(estimate.mean_m.x(), 30.0, 1e-3);
  EXPECT_NEAR(estimate.accuracy_m, std::sqrt(0.68) * radius, 0.1);
  EXPECT_NEAR(estimate.covariance_m2(0, 0), radius * radius / 4.0, 1.0);
}

TEST(EstimateTest, LevelIsTheOneWithMostMass) {
  Site site = OpenSite(4.0, 4.0);
  site.floors = {{-1, -3.0, "basement"}, {0, 0.0, "ground"}};
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  SetMass(posterior, {{map->Index(0, 1, 1), 0.3f}, {map->Index(1, 5, 5), 0.7f}});
  Estimator estimator;
  const Estimate estimate = estimator.Compute(posterior);
  EXPECT_EQ(estimate.level, 0);
  EXPECT_NEAR(estimate.level_probability, 0.7, 1e-6);
  EXPECT_DOUBLE_EQ(estimate.z_m, 1.2);
}

}  // namespace
}  // namespace rttloc::core
