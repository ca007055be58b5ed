#include "core/crossing_loss.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include "core/grid_posterior.h"
#include "core/rssi_calibration.h"
#include "core/sim/rng.h"
#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::MakeAp;

// A 40 x 20 m floor: an AP at (4, 10), a shelf from x 8 to 10 (y 4..16) and a wall at x = 20
// from y = 0 to 12; the floor above the wall's end is open.
Site ShelfAndWall() {
  Site site = testing::OpenSite(40, 20);
  site.aps.push_back(MakeAp("ap", 4.0, 10.0, 3.0, {"a0:00:00:00:00:01"}));
  site.aps.push_back(MakeAp("far", 36.0, 4.0, 3.0, {"a0:00:00:00:00:02"}));
  site.obstacles.push_back({0, {{8, 4}, {10, 4}, {10, 16}, {8, 16}}, "shelf"});
  site.walls.push_back({0, {20, 0}, {20, 12}});
  return site;
}

CrossingLossParams ShelfAndWallLosses() {
  CrossingLossParams params;
  params.wall_db = 6.0;
  params.obstacle_edge_db["shelf"] = 1.5;
  params.obstacle_edge_db["table"] = 4.0;  // no table on this floor
  params.max_db = 20.0;
  return params;
}

TEST(CrossingLossTest, APathAddsTheLossOfEveryWallAndObstacleEdgeItCrosses) {
  const Site site = ShelfAndWall();
  const GridMap map = *GridMap::Build(site, GridOptions{});
  const CrossingLossMap losses(site, map, ShelfAndWallLosses(), 3.0);
  ASSERT_TRUE(losses.enabled());
  EXPECT_DOUBLE_EQ(losses.LossDb(0, {6.0, 10.0}, 0), 0.0);        // before the shelf
  EXPECT_DOUBLE_EQ(losses.LossDb(0, {15.0, 10.0}, 0), 3.0);       // through the shelf
  EXPECT_DOUBLE_EQ(losses.LossDb(0, {30.0, 6.0}, 0), 3.0 + 6.0);  // and the wall
  EXPECT_DOUBLE_EQ(losses.LossDb(0, {30.0, 18.0}, 0), 3.0);       // over the wall's end
  EXPECT_DOUBLE_EQ(losses.LossDb(0, {30.0, 6.0}, 1), 0.0);        // another level
  CrossingLossParams capped = ShelfAndWallLosses();
  capped.max_db = 5.0;
  EXPECT_DOUBLE_EQ(CrossingLossMap(site, map, capped, 3.0).LossDb(0, {30.0, 6.0}, 0), 5.0);
  EXPECT_FALSE(CrossingLossMap(site, map, CrossingLossParams{}, 3.0).enabled());
}

TEST(CrossingLossTest, EveryCellKeepsItsLossInQuarterDecibelsAndItsDistanceFactor) {
  const Site site = ShelfAndWall();
  const GridMap map = *GridMap::Build(site, GridOptions{});
  const CrossingLossMap losses(site, map, ShelfAndWallLosses(), 2.5);
  const CellScale& cells = losses.CellsOf(0);
  EXPECT_EQ(&cells, &losses.CellsOf(0));  // computed once
  ASSERT_EQ(cells.level_index, 0);
  ASSERT_EQ(cells.codes.size(), map.cells_per_level());
  const Eigen::Vector2i through = map.CellOf({30.1, 6.1});
  const Eigen::Vector2i open = map.CellOf({6.1, 10.1});
  const uint8_t code = cells.codes[map.Index(0, through.y(), through.x())];
  EXPECT_EQ(code, 36);  // 9 dB
  EXPECT_NEAR(cells.factors[code], std::pow(10.0, 9.0 / 25.0), 1e-5);
  EXPECT_EQ(cells.codes[map.Index(0, open.y(), open.x())], 0);
  EXPECT_FLOAT_EQ(cells.factors[0], 1.0f);
  // The farthest any cell's distance is stretched: its largest loss, shelf and wall (9 dB).
  EXPECT_NEAR(cells.max_factor, std::pow(10.0, 9.0 / 25.0), 1e-5);
}

TEST(CrossingLossTest, TheGridTakesEachCellsRateAtItsScaledDistance) {
  const Site site = ShelfAndWall();
  const GridMap map = *GridMap::Build(site, GridOptions{});
  const CrossingLossMap losses(site, map, ShelfAndWallLosses(), 3.0);
  const RssiModel model{RssiModelParams{}};
  const Eigen::Vector3d ap = site.aps[0].position;
  RateVector rate = BuildRssiRateVector(model, -70.0, -30.0, 0.0, ap,
                                        60.0 * losses.CellsOf(0).max_factor, 0.1, 1.0);
  rate.cell_scale = &losses.CellsOf(0);
  GridPosterior posterior(map);
  posterior.Update(std::vector<RateVector>{rate});
  // From a uniform start, any two free cells keep the ratio of the rates at their distances, each
  // multiplied by the cell's own factor.
  auto expected = [&](const Eigen::Vector2d& xy) {
    const Eigen::Vector2i cell = map.CellOf(xy);
    const double d = (Eigen::Vector3d(map.CellX(cell.x()), map.CellY(cell.y()), 1.2) - ap).norm();
    const uint8_t code = rate.cell_scale->codes[map.Index(0, cell.y(), cell.x())];
    return static_cast<double>(rate.At(d * rate.cell_scale->factors[code]));
  };
  auto value = [&](const Eigen::Vector2d& xy) {
    const Eigen::Vector2i cell = map.CellOf(xy);
    return static_cast<double>(posterior.values()[map.Index(0, cell.y(), cell.x())]);
  };
  const Eigen::Vector2d shelved(14.1, 18.6), walled(30.1, 6.1), beyond(30.1, 18.1);
  EXPECT_NEAR(value(walled) / value(shelved), expected(walled) / expected(shelved), 1e-4);
  EXPECT_NEAR(value(beyond) / value(shelved), expected(beyond) / expected(shelved), 1e-4);
  // The factors are not all 1: the walled cell's rate is not the one at its plain distance.
  const Eigen::Vector2i cell = map.CellOf(walled);
  const double plain_m =
      (Eigen::Vector3d(map.CellX(cell.x()), map.CellY(cell.y()), 1.2) - ap).norm();
  EXPECT_GT(std::fabs(expected(walled) - rate.At(plain_m)), 0.05);
}

// Levels drawn from the multi-wall model itself at random places, 5% of them wild.
std::vector<LevelSample> DrawLevels(const Site& site, double exponent,
                                    const CrossingLossParams& truth, int count, uint64_t seed) {
  const GridMap map = *GridMap::Build(site, GridOptions{});
  const CrossingLossMap losses(site, map, truth, exponent);
  Rng rng(seed);
  std::vector<LevelSample> samples;
  const double p0_dbm[2] = {-28.0, -33.0};
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d xy(rng.Uniform(0.5, 39.5), rng.Uniform(0.5, 19.5));
    if (xy.x() > 7.8 && xy.x() < 10.2 && xy.y() > 3.8 && xy.y() < 16.2) continue;  // the shelf
    for (int ap = 0; ap < 2; ++ap) {
      const double d = (site.aps[ap].position - Eigen::Vector3d(xy.x(), xy.y(), 1.2)).norm();
      double level =
          RssiMeanDbm(p0_dbm[ap], exponent, d) - losses.LossDb(ap, xy, 0) + rng.Normal(0.0, 3.0);
      if (rng.Uniform() < 0.05) level = rng.Uniform(-100.0, -20.0);
      samples.push_back({ap, BandFamily::k5g, level, xy, 0, d});
    }
  }
  return samples;
}

TEST(CrossingLossFitTest, RecoversTheExponentAndTheLossesFromLevelsAtKnownPlaces) {
  const Site site = ShelfAndWall();
  CrossingLossParams truth = ShelfAndWallLosses();
  truth.obstacle_edge_db.erase("table");
  truth.max_db = kNoCapDb;
  const std::vector<LevelSample> samples = DrawLevels(site, 2.5, truth, 1500, 3);
  const auto fit = FitCrossingLosses(site, samples);
  ASSERT_TRUE(fit.has_value()) << fit.error().ToString();
  EXPECT_NEAR(fit->exponent, 2.5, 0.1);
  EXPECT_NEAR(fit->losses.wall_db, 6.0, 0.6);
  ASSERT_EQ(fit->losses.obstacle_edge_db.count("shelf"), 1u);
  EXPECT_NEAR(fit->losses.obstacle_edge_db.at("shelf"), 1.5, 0.3);
  EXPECT_DOUBLE_EQ(fit->losses.max_db, kNoCapDb);  // the fit has no cap
  EXPECT_NEAR(fit->residual_sd_db, 3.0, 0.5);      // the wild 5% do not widen it
  EXPECT_EQ(fit->radios, 2u);
  EXPECT_GT(fit->wall_crossings, 100u);
  EXPECT_GT(fit->obstacle_edge_crossings.at("shelf"), 100u);
}

TEST(CrossingLossFitTest, ALossThatIsNotThereIsHeldAtZeroNotFittedBelowIt) {
  const Site site = ShelfAndWall();
  CrossingLossParams truth;
  truth.obstacle_edge_db["shelf"] = 2.0;  // the wall costs nothing
  const std::vector<LevelSample> samples = DrawLevels(site, 3.0, truth, 1500, 5);
  const auto fit = FitCrossingLosses(site, samples);
  ASSERT_TRUE(fit.has_value()) << fit.error().ToString();
  EXPECT_GE(fit->losses.wall_db, 0.0);
  EXPECT_LT(fit->losses.wall_db, 0.5);
  EXPECT_NEAR(fit->losses.obstacle_edge_db.at("shelf"), 2.0, 0.3);
}

TEST(CrossingLossFitTest, TooFewLevelsAreRefusedWithTheCounts) {
  const Site site = ShelfAndWall();
  const std::vector<LevelSample> samples = DrawLevels(site, 3.0, ShelfAndWallLosses(), 3, 1);
  const auto fit = FitCrossingLosses(site, samples);
  ASSERT_FALSE(fit.has_value());
  EXPECT_NE(fit.error().ToString().find("cannot fit"), std::string::npos) << fit.error().ToString();
  const auto none = FitCrossingLosses(site, {});
  ASSERT_FALSE(none.has_value());
  EXPECT_NE(none.error().ToString().find("no scan level"), std::string::npos)
      << none.error().ToString();
}

// A 160 x 80 m floor: an AP at each end, five shelves between them, and a wall across the
// middle with a gap at its top.
Site Aisles() {
  Site site = testing::OpenSite(160, 80);
  site.aps.push_back(MakeAp("west", 6.0, 40.0, 3.0, {"a0:00:00:00:00:01"}));
  site.aps.push_back(MakeAp("east", 154.0, 40.0, 3.0, {"a0:00:00:00:00:02"}));
  for (double x : {24.0, 48.0, 104.0, 120.0, 136.0}) {
    site.obstacles.push_back({0, {{x, 8}, {x + 4, 8}, {x + 4, 60}, {x, 60}}, "shelf"});
  }
  site.walls.push_back({0, {80, 0}, {80, 64}});
  return site;
}

// Levels whose shadowing is shared within each AP's kLevelClusterCellM cell (as a building's is
// over a few metres), plus a little of their own.
std::vector<LevelSample> DrawShadowedLevels(const Site& site, const CrossingLossParams& truth,
                                            double exponent, int places, uint64_t seed) {
  const GridMap map = *GridMap::Build(site, GridOptions{});
  const CrossingLossMap losses(site, map, truth, exponent);
  Rng rng(seed);
  std::map<std::tuple<int, int, int>, double> shadow_db;
  std::vector<LevelSample> samples;
  while (samples.size() < static_cast<size_t>(2 * places)) {
    const Eigen::Vector2d xy(rng.Uniform(0.5, 159.5), rng.Uniform(0.5, 79.5));
    bool in_shelf = false;
    for (const Obstacle& shelf : site.obstacles) {
      in_shelf |= xy.x() > shelf.polygon[0].x() - 0.2 && xy.x() < shelf.polygon[1].x() + 0.2 &&
                  xy.y() > 7.8 && xy.y() < 60.2;
    }
    if (in_shelf) continue;
    for (int ap = 0; ap < 2; ++ap) {
      const auto cell = std::make_tuple(ap, static_cast<int>(xy.x() / kLevelClusterCellM),
                                        static_cast<int>(xy.y() / kLevelClusterCellM));
      if (!shadow_db.contains(cell)) shadow_db[cell] = rng.Normal(0.0, 3.0);
      const double d = (site.aps[ap].position - Eigen::Vector3d(xy.x(), xy.y(), 1.2)).norm();
      const double level = RssiMeanDbm(-30.0, exponent, d) - losses.LossDb(ap, xy, 0) +
                           shadow_db[cell] + rng.Normal(0.0, 1.5);
      samples.push_back({ap, BandFamily::k5g, level, xy, 0, d});
    }
  }
  return samples;
}

// The intervals must hold the truth about as often as they say, although the levels of one cell
// are far from independent: resampled one by one, they would be several times too narrow.
TEST(CrossingLossFitTest, TheBootstrapIntervalsHoldTheTruthAsOftenAsTheySay) {
  const Site site = Aisles();
  CrossingLossParams truth;
  truth.wall_db = 6.0;
  truth.obstacle_edge_db["shelf"] = 1.0;
  int held_exponent = 0, held_wall = 0, held_shelf = 0;
  constexpr int kDraws = 12;
  for (int seed = 1; seed <= kDraws; ++seed) {
    const std::vector<LevelSample> samples = DrawShadowedLevels(site, truth, 2.4, 800, seed);
    const auto fit = FitCrossingLosses(site, samples, 100, seed);
    ASSERT_TRUE(fit.has_value()) << fit.error().ToString();
    ASSERT_TRUE(fit->exponent_ci95 && fit->wall_db_ci95);
    ASSERT_EQ(fit->obstacle_edge_db_ci95.count("shelf"), 1u);
    EXPECT_GE(fit->clusters, 60u);
    const auto holds = [](const LossInterval& interval, double value) {
      return interval.low <= value && value <= interval.high;
    };
    held_exponent += holds(*fit->exponent_ci95, 2.4);
    held_wall += holds(*fit->wall_db_ci95, 6.0);
    held_shelf += holds(fit->obstacle_edge_db_ci95.at("shelf"), 1.0);
  }
  EXPECT_GE(held_exponent, kDraws - 3);
  EXPECT_GE(held_wall, kDraws - 3);
  EXPECT_GE(held_shelf, kDraws - 3);
}

// Sixteen times the levels in the same cells share the same shadows: the intervals hardly narrow
// (one by one, the levels would halve them twice).
TEST(CrossingLossFitTest, MoreLevelsInTheSameCellsDoNotNarrowTheIntervalsAndNoDrawsGiveNone) {
  const Site site = Aisles();
  CrossingLossParams truth;
  truth.wall_db = 6.0;
  truth.obstacle_edge_db["shelf"] = 1.0;
  const auto many = FitCrossingLosses(site, DrawShadowedLevels(site, truth, 2.4, 1600, 7));
  const auto few = FitCrossingLosses(site, DrawShadowedLevels(site, truth, 2.4, 100, 7));
  ASSERT_TRUE(many.has_value() && few.has_value());
  ASSERT_TRUE(many->wall_db_ci95 && few->wall_db_ci95);
  const auto width = [](const LossInterval& interval) { return interval.high - interval.low; };
  EXPECT_GT(width(*many->wall_db_ci95), 0.6 * width(*few->wall_db_ci95));
  EXPECT_GT(width(*many->exponent_ci95), 0.6 * width(*few->exponent_ci95));
  EXPECT_GT(width(many->obstacle_edge_db_ci95.at("shelf")),
            0.6 * width(few->obstacle_edge_db_ci95.at("shelf")));

  const auto unbootstrapped =
      FitCrossingLosses(site, DrawShadowedLevels(site, truth, 2.4, 400, 7), 0);
  ASSERT_TRUE(unbootstrapped.has_value());
  EXPECT_FALSE(unbootstrapped->exponent_ci95 || unbootstrapped->wall_db_ci95);
  EXPECT_TRUE(unbootstrapped->obstacle_edge_db_ci95.empty());
}

TEST(CrossingLossTest, BadLossesAreRefused) {
  CrossingLossParams params;
  params.wall_db = -1.0;
  EXPECT_FALSE(params.Validate().has_value());
  params.wall_db = 5.0;
  params.obstacle_edge_db[""] = 1.0;
  EXPECT_FALSE(params.Validate().has_value());
  params.obstacle_edge_db.clear();
  params.max_db = 61.0;
  EXPECT_FALSE(params.Validate().has_value());
  params.max_db = 20.0;
  EXPECT_TRUE(params.Validate().has_value());
}

// The RSSI learner takes the losses into account: an AP heard mostly through a wall is learned
// at its true level at 1 m, where the plain log-distance model learns it several dB too low.
TEST(CrossingLossTest, TheRssiLearnerFitsP0sBehindWallsWithTheirLosses) {
  Site site = ShelfAndWall();
  const GridMap map = *GridMap::Build(site, GridOptions{});
  CrossingLossParams truth;
  truth.wall_db = 8.0;
  truth.max_db = 20.0;
  RssiModelParams params;
  const RssiModel model(params);
  const CrossingLossMap losses(site, map, truth, params.exponent);
  auto learned_p0 = [&](const CrossingLossMap* crossing) {
    RssiCalibrator calibrator(site, map, model, RssiCalibrationOptions{}, crossing);
    Rng rng(11);
    double t = 0.0;
    for (int scan = 0; scan < 800; ++scan, t += 3.0) {
      const Eigen::Vector2d xy(rng.Uniform(21.0, 39.5), rng.Uniform(0.5, 11.5));  // behind the wall
      std::vector<RssiLevel> levels;
      for (int ap = 0; ap < 2; ++ap) {
        const double d = (site.aps[ap].position - Eigen::Vector3d(xy.x(), xy.y(), 1.2)).norm();
        levels.push_back({ap, BandFamily::k5g,
                          RssiMeanDbm(-30.0, params.exponent, d) - losses.LossDb(ap, xy, 0) +
                              rng.Normal(0.0, 3.0)});
      }
      calibrator.Observe(t, levels, PriorFix{t - 0.25, xy, 1.2, 1.0});
    }
    return calibrator.P0(0, BandFamily::k5g)->p0_dbm;
  };
  EXPECT_NEAR(learned_p0(&losses), -30.0, 1.0);
  EXPECT_LT(learned_p0(nullptr), -33.0);
}

}  // namespace
}  // namespace rttloc::core
