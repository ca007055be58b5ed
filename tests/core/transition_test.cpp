#include "core/transition.h"

#include <gtest/gtest.h>

#include <numeric>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::OpenSite;

double Sum(std::span<const float> values) {
  return std::accumulate(values.begin(), values.end(), 0.0);
}

void PointMass(GridPosterior& posterior, size_t index) {
  auto values = posterior.mutable_values();
  std::fill(values.begin(), values.end(), 0.0f);
  values[index] = 1.0f;
}

MotionOptions WalkOnly() {
  MotionOptions options;
  options.relocalize_per_s = 0.0;
  options.level_change_per_s = 0.0;
  return options;
}

// Per-axis variance (m^2) of the mass around (x, y).
Eigen::Vector2d Variance(const GridPosterior& posterior, double x, double y) {
  const GridMap& map = posterior.map();
  Eigen::Vector2d variance = Eigen::Vector2d::Zero();
  for (int iy = 0; iy < map.ny(); ++iy) {
    for (int ix = 0; ix < map.nx(); ++ix) {
      const double p = posterior.values()[map.Index(0, iy, ix)];
      variance +=
          p * Eigen::Vector2d(std::pow(map.CellX(ix) - x, 2), std::pow(map.CellY(iy) - y, 2));
    }
  }
  return variance;
}

TEST(TransitionTest, StepVarianceIsHornsStepOrPersistentDiffusion) {
  MotionOptions options;
  options.speed_mps = 1.0;
  options.heading_persistence_s = 0.0;
  EXPECT_DOUBLE_EQ(StepVariance(options, 0.25), 0.0625);  // (v dt)^2
  options.heading_persistence_s = 2.0;
  EXPECT_DOUBLE_EQ(StepVariance(options, 0.25), 0.5);  // v^2 dt tau
  options.max_dt_s = 1.0;
  EXPECT_DOUBLE_EQ(StepVariance(options, 10.0), 2.0);  // gaps are capped
}

TEST(TransitionTest, InOpenSpaceAPointMassSpreadsWithExactlyTheStepVariance) {
  auto map = GridMap::Build(OpenSite(20.0, 20.0), GridOptions{});
  GridPosterior posterior(*map);
  for (double speed : {0.3, 1.0, 2.5, 6.0}) {
    MotionOptions options = WalkOnly();
    options.speed_mps = speed;
    Transition transition(*map, options);
    PointMass(posterior, map->Index(0, 20, 20));
    transition.Predict(posterior, 0.25);
    const Eigen::Vector2d variance = Variance(posterior, map->CellX(20), map->CellY(20));
    EXPECT_NEAR(variance.x(), StepVariance(options, 0.25), 1e-5) << speed;
    EXPECT_NEAR(variance.y(), StepVariance(options, 0.25), 1e-5) << speed;
    EXPECT_NEAR(Sum(posterior.values()), 1.0, 1e-6);
  }
}

TEST(TransitionTest, ConservesMassAndNeverFillsBlockedCells) {
  Site site = OpenSite(10.0, 10.0);
  site.obstacles.push_back({0, {{3, 1}, {4, 1}, {4, 9}, {3, 9}}, "shelf"});
  site.obstacles.push_back({0, {{6, 0}, {7, 0}, {7, 6}, {6, 6}}, "shelf"});
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  MotionOptions options;
  options.speed_mps = 1.4;
  Transition transition(*map, options);
  for (int step = 0; step < 40; ++step) {
    transition.Predict(posterior, step % 3 == 0 ? 1.7 : 0.25);
    EXPECT_NEAR(Sum(posterior.values()), 1.0, 1e-5) << step;
  }
  for (size_t i = 0; i < map->cell_count(); ++i) {
    if (!map->IsFree(i)) {
      EXPECT_EQ(posterior.values()[i], 0.0f) << i;
    }
  }
}

TEST(TransitionTest, NoMassCrossesAWall) {
  Site site = OpenSite(10.0, 4.0);
  site.walls.push_back({0, {5.0, -1.0}, {5.0, 5.0}});  // splits the site in two
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  Transition transition(*map, WalkOnly());
  PointMass(posterior, map->Index(0, 4, 8));  // x = 4.25, next to the wall
  for (int step = 0; step < 200; ++step) transition.Predict(posterior, 0.5);
  double right = 0.0;
  for (int iy = 0; iy < map->ny(); ++iy) {
    for (int ix = 10; ix < map->nx(); ++ix) right += posterior.values()[map->Index(0, iy, ix)];
  }
  EXPECT_EQ(right, 0.0);
  EXPECT_NEAR(Sum(posterior.values()), 1.0, 1e-5);
  // ... while the left half has filled up.
  EXPECT_GT(posterior.values()[map->Index(0, 0, 0)], 0.004f);  // uniform would be 0.0125
}

TEST(TransitionTest, MassGoesAroundTheEndOfAWall) {
  Site site = OpenSite(10.0, 6.0);
  site.walls.push_back({0, {5.0, -1.0}, {5.0, 4.0}});  // open above y = 4
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  Transition transition(*map, WalkOnly());
  PointMass(posterior, map->Index(0, 1, 8));
  for (int step = 0; step < 200; ++step) transition.Predict(posterior, 0.5);
  EXPECT_GT(posterior.values()[map->Index(0, 1, 11)], 0.001f);
}

TEST(TransitionTest, LevelChangesAndRelocalisationConserveMass) {
  Site site = OpenSite(4.0, 4.0);
  site.floors = {{0, 0.0, "a"}, {1, 3.0, "b"}, {2, 6.0, "c"}};
  auto map = GridMap::Build(site, GridOptions{});
  GridPosterior posterior(*map);
  MotionOptions options;
  options.level_change_per_s = 0.2;
  options.relocalize_per_s = 0.1;
  Transition transition(*map, options);
  PointMass(posterior, map->Index(0, 3, 3));
  transition.Predict(posterior, 1.0);
  EXPECT_NEAR(Sum(posterior.values()), 1.0, 1e-5);
  double level1 = 0.0;
  for (size_t i = map->cells_per_level(); i < 2 * map->cells_per_level(); ++i) {
    level1 += posterior.values()[i];
  }
  // Half of 1 - e^{-0.2} moved up from level 0; relocalisation adds a third of 1 - e^{-0.1}.
  const double moved = 0.5 * (1 - std::exp(-0.2));
  const double uniform = 1 - std::exp(-0.1);
  EXPECT_NEAR(level1, moved * (1 - uniform) + uniform / 3.0, 1e-4);
}

}  // namespace
}  // namespace rttloc::core
