#include "core/grid_map.h"

#include <gtest/gtest.h>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::OpenSite;

TEST(GridMapTest, CellsCoverTheBoundsWithCentresAtHalfCells) {
  auto map = GridMap::Build(OpenSite(10.0, 4.2), GridOptions{});
  ASSERT_TRUE(map.has_value());
  EXPECT_EQ(map->nx(), 20);
  EXPECT_EQ(map->ny(), 9);  // 4.2 m needs 9 cells of 0.5 m
  EXPECT_EQ(map->cell_count(), 180u);
  EXPECT_EQ(map->free_count(), 180u);
  EXPECT_DOUBLE_EQ(map->CellX(0), 0.25);
  EXPECT_DOUBLE_EQ(map->CellY(8), 4.25);
  EXPECT_EQ(map->CellOf({9.99, 0.01}), Eigen::Vector2i(19, 0));
  EXPECT_EQ(map->CellOf({-5.0, 50.0}), Eigen::Vector2i(0, 8));  // clamped
  EXPECT_DOUBLE_EQ(map->DeviceZ(0), 1.2);
}

TEST(GridMapTest, ObstaclesBlockTheCellsWhoseCentreTheyCover) {
  Site site = OpenSite(4.0, 4.0);
  site.obstacles.push_back({0, {{1.0, 1.0}, {2.0, 1.0}, {2.0, 3.0}, {1.0, 3.0}}, "shelf"});
  auto map = GridMap::Build(site, GridOptions{});
  ASSERT_TRUE(map.has_value());
  // Centres x in {1.25, 1.75}, y in {1.25 .. 2.75}: 2 x 4 cells.
  EXPECT_EQ(map->free_count(), 64u - 8u);
  EXPECT_FALSE(map->IsFree(map->Index(0, 2, 2)));
  EXPECT_FALSE(map->IsFree(map->Index(0, 5, 3)));
  EXPECT_TRUE(map->IsFree(map->Index(0, 6, 2)));
  EXPECT_TRUE(map->IsFree(map->Index(0, 2, 4)));
}

TEST(GridMapTest, FreeCellDistanceHistogramCountsEveryFreeCellOnceByItsDistance) {
  Site site = OpenSite(4.0, 4.0);
  site.obstacles.push_back({0, {{1.0, 1.0}, {2.0, 1.0}, {2.0, 3.0}, {1.0, 3.0}}, "shelf"});
  auto map = GridMap::Build(site, GridOptions{});
  ASSERT_TRUE(map.has_value());
  // From above the centre of cell (0, 0), at the device height: that cell is at 0 m.
  const Eigen::Vector3d point(0.25, 0.25, map->DeviceZ(0));
  const std::vector<double> counts = FreeCellDistanceHistogram(*map, point, 1.0);
  double total = 0.0;
  for (double c : counts) total += c;
  EXPECT_EQ(total, static_cast<double>(map->free_count()));
  // Bin 0 (under 1 m): cells (0,0), (1,0), (0,1), (1,1) at 0, 0.5, 0.5, 0.71 m.
  EXPECT_EQ(counts[0], 4.0);
  // The farthest cell, (7, 7), is 4.95 m away.
  EXPECT_EQ(counts.size(), 5u);
}

TEST(GridMapTest, WallsCloseTheEdgesTheyCross) {
  Site site = OpenSite(4.0, 4.0);
  site.walls.push_back({0, {2.0, 0.0}, {2.0, 4.0}});  // vertical wall at x = 2
  site.walls.push_back({0, {0.0, 1.0}, {1.0, 1.0}});  // short horizontal wall at y = 1
  auto map = GridMap::Build(site, GridOptions{});
  ASSERT_TRUE(map.has_value());
  for (int iy = 0; iy < 8; ++iy) {
    EXPECT_TRUE(map->EastClosed(map->Index(0, iy, 3))) << iy;   // 1.75 -> 2.25 crosses x = 2
    EXPECT_FALSE(map->EastClosed(map->Index(0, iy, 2))) << iy;  // 1.25 -> 1.75 does not
  }
  EXPECT_TRUE(map->NorthClosed(map->Index(0, 1, 0)));   // y 0.75 -> 1.25 at x = 0.25
  EXPECT_TRUE(map->NorthClosed(map->Index(0, 1, 1)));   // at x = 0.75
  EXPECT_FALSE(map->NorthClosed(map->Index(0, 1, 2)));  // x = 1.25 is past the wall's end
  EXPECT_FALSE(map->NorthClosed(map->Index(0, 2, 0)));
  EXPECT_EQ(map->free_count(), 64u);  // walls block edges, not cells
}

TEST(GridMapTest, LevelsAreStackedLayersAtTheirFloorHeights) {
  Site site = OpenSite(2.0, 2.0);
  site.floors = {{0, 0.0, "ground"}, {1, 3.5, "first"}};
  site.obstacles.push_back({1, {{0.0, 0.0}, {1.0, 0.0}, {1.0, 1.0}, {0.0, 1.0}}, ""});
  GridOptions options;
  options.device_height_m = 1.0;
  auto map = GridMap::Build(site, options);
  ASSERT_TRUE(map.has_value());
  EXPECT_EQ(map->level_count(), 2);
  EXPECT_EQ(map->cell_count(), 32u);
  EXPECT_EQ(map->free_count(), 28u);
  EXPECT_DOUBLE_EQ(map->DeviceZ(1), 4.5);
  EXPECT_EQ(map->LevelIndex(1), 1);
  EXPECT_EQ(map->LevelIndex(7), -1);
  EXPECT_TRUE(map->IsFree(map->Index(0, 0, 0)));
  EXPECT_FALSE(map->IsFree(map->Index(1, 0, 0)));
}

TEST(GridMapTest, RejectsGridsThatAreTooLargeOrFullyBlocked) {
  GridOptions options;
  options.max_cells = 1000;
  auto big = GridMap::Build(OpenSite(100.0, 100.0), options);
  ASSERT_FALSE(big.has_value());
  EXPECT_NE(big.error().message.find("limit"), std::string::npos);
  Site blocked = OpenSite(2.0, 2.0);
  blocked.obstacles.push_back({0, {{-1, -1}, {3, -1}, {3, 3}, {-1, 3}}, ""});
  EXPECT_FALSE(GridMap::Build(blocked, GridOptions{}).has_value());
  options = GridOptions{};
  options.cell_m = 0.0;
  EXPECT_FALSE(GridMap::Build(OpenSite(2.0, 2.0), options).has_value());
}

}  // namespace
}  // namespace rttloc::core
