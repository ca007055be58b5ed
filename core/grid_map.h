// The grid's geometry: square cells over the site's bounds, one layer per floor, with the cells
// that obstacles cover blocked and the cell edges that walls cross closed (Horn 2022 sec. 6: "walls
// through which it is known the initiator cannot pass"). Conventions: cell (ix, iy) of level index
// l has its centre at origin + ((ix + 0.5) cell_m, (iy + 0.5) cell_m); index = (l * ny + iy) * nx +
// ix.
#ifndef RTTLOC_CORE_GRID_MAP_H_
#define RTTLOC_CORE_GRID_MAP_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/geometry.h"
#include "core/result.h"
#include "core/site.h"

namespace rttloc::core {

struct GridOptions {
  double cell_m = 0.5;
  double device_height_m = 1.2;  // above the floor: where the device is carried
  size_t max_cells = 8'000'000;  // guard against a site that would not fit in memory

  Result<void> Validate() const;
};

class GridMap {
 public:
  static Result<GridMap> Build(const Site& site, const GridOptions& options);

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int level_count() const { return static_cast<int>(level_ids_.size()); }
  double cell_m() const { return cell_m_; }
  const Eigen::Vector2d& origin() const { return origin_; }
  size_t cell_count() const { return free_.size(); }
  size_t cells_per_level() const { return static_cast<size_t>(nx_) * ny_; }
  size_t free_count() const { return free_count_; }

  size_t Index(int level_index, int iy, int ix) const {
    return (static_cast<size_t>(level_index) * ny_ + iy) * nx_ + ix;
  }
  double CellX(int ix) const { return origin_.x() + (ix + 0.5) * cell_m_; }
  double CellY(int iy) const { return origin_.y() + (iy + 0.5) * cell_m_; }
  // The cell containing a point, clamped to the grid.
  Eigen::Vector2i CellOf(const Eigen::Vector2d& point_m) const;

  // Site level number of a level index, and back (-1 for an unknown level).
  int LevelId(int level_index) const { return level_ids_[level_index]; }
  int LevelIndex(int level_id) const;
  // Absolute height of the device on a level.
  double DeviceZ(int level_index) const { return device_z_m_[level_index]; }

  bool IsFree(size_t index) const { return free_[index] != 0; }
  // Whether a wall closes the edge from cell `index` to its +x (east) or +y (north) neighbour.
  bool EastClosed(size_t index) const { return east_closed_[index] != 0; }
  bool NorthClosed(size_t index) const { return north_closed_[index] != 0; }

  const std::vector<uint8_t>& free_mask() const { return free_; }

 private:
  GridMap() = default;
  void BlockObstacles(const Site& site);
  void CloseWallEdges(const Site& site);

  int nx_ = 0, ny_ = 0;
  double cell_m_ = 0.5;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  std::vector<int> level_ids_;
  std::vector<double> device_z_m_;
  std::vector<uint8_t> free_;
  std::vector<uint8_t> east_closed_;
  std::vector<uint8_t> north_closed_;
  size_t free_count_ = 0;
};

// How many free cells (at the device height of their level) lie at each distance from `point_m`
// (absolute), in bins of `bin_m`: bin b counts distances in [b bin_m, (b + 1) bin_m). The
// distribution of an AP's distance from a device that could be anywhere on the floor.
std::vector<double> FreeCellDistanceHistogram(const GridMap& map, const Eigen::Vector3d& point_m,
                                              double bin_m);

// Free cells about `spacing_m` apart on every level, at the device height (absolute): places the
// device could be, few enough to sum a likelihood over. A floor too small or too cluttered for the
// lattice gives every free cell.
std::vector<Eigen::Vector3d> FreeFloorLattice(const GridMap& map, double spacing_m);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_GRID_MAP_H_
