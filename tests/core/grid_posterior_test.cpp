#include "core/grid_posterior.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::OpenSite;

double Sum(std::span<const float> values) {
  return std::accumulate(values.begin(), values.end(), 0.0);
}

TEST(GridPosteriorTest, StartsUniformOverFreeCells) {
  Site site = OpenSite(3.0, 2.0);
  site.obstacles.push_back({0, {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, ""});
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  EXPECT_NEAR(Sum(posterior.values()), 1.0, 1e-6);
  EXPECT_EQ(posterior.values()[map->Index(0, 0, 0)], 0.0f);
  EXPECT_FLOAT_EQ(posterior.values()[map->Index(0, 3, 5)], 1.0f / 20.0f);
}

TEST(GridPosteriorTest, UpdateMultipliesEachCellByTheRateAtIts3dDistance) {
  auto map = GridMap::Build(OpenSite(10.0, 8.0), GridOptions{});
  GridPosterior posterior(*map);
  const OneSidedModel model{OneSidedModelParams{}};
  const Eigen::Vector3d ap(3.0, 4.0, 6.5);
  const std::vector<RateVector> rates = {BuildRateVector(model, 9.0, ap, 20.0, 0.1)};
  posterior.Update(rates);
  EXPECT_NEAR(Sum(posterior.values()), 1.0, 1e-5);
  // Uniform prior: the posterior is the rate at each cell's distance, normalised.
  double total = 0.0;
  for (int iy = 0; iy < map->ny(); ++iy) {
    for (int ix = 0; ix < map->nx(); ++ix) {
      total += rates[0].At((Eigen::Vector3d(map->CellX(ix), map->CellY(iy), 1.2) - ap).norm());
    }
  }
  for (int iy = 0; iy < map->ny(); iy += 3) {
    for (int ix = 0; ix < map->nx(); ix += 3) {
      const double distance = (Eigen::Vector3d(map->CellX(ix), map->CellY(iy), 1.2) - ap).norm();
      EXPECT_NEAR(posterior.values()[map->Index(0, iy, ix)], rates[0].At(distance) / total, 1e-7)
          << ix << "," << iy;
    }
  }
}

TEST(GridPosteriorTest, SeveralRatesMultiplyAndBlockedCellsStayEmpty) {
  Site site = OpenSite(6.0, 6.0);
  site.obstacles.push_back({0, {{2, 2}, {4, 2}, {4, 4}, {2, 4}}, ""});
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  const TwoSidedRatioModel model{TwoSidedModelParams{}};
  const std::vector<RateVector> rates = {BuildRateVector(model, 3.0, {0, 0, 1.2}, 12.0, 0.05),
                                         BuildRateVector(model, 4.0, {6, 0, 1.2}, 12.0, 0.05)};
  posterior.Update(rates);
  const size_t a = map->Index(0, 1, 1), b = map->Index(0, 9, 10);
  auto product = [&](int ix, int iy) {
    const Eigen::Vector3d cell(map->CellX(ix), map->CellY(iy), 1.2);
    return rates[0].At((cell - rates[0].ap_position_m).norm()) *
           rates[1].At((cell - rates[1].ap_position_m).norm());
  };
  EXPECT_NEAR(posterior.values()[a] / posterior.values()[b], product(1, 1) / product(10, 9),
              1e-4 * product(1, 1) / product(10, 9));
  EXPECT_EQ(posterior.values()[map->Index(0, 5, 5)], 0.0f);
  EXPECT_NEAR(Sum(posterior.values()), 1.0, 1e-5);
}

TEST(GridPosteriorTest, AllZeroUpdateRestartsUniform) {
  auto map = GridMap::Build(OpenSite(2.0, 2.0), GridOptions{});
  GridPosterior posterior(*map);
  RateVector zero;
  zero.values = {0.0f, 0.0f};
  const std::vector<RateVector> rates = {zero};
  const auto stats = posterior.Update(rates);
  EXPECT_TRUE(stats.reset);
  EXPECT_FLOAT_EQ(posterior.values()[0], 1.0f / 16.0f);
}

}  // namespace
}  // namespace rttloc::core
