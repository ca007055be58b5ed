#include "core/grid_map.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rttloc::core {
Result<void> GridOptions::Validate() const {
  if (!(cell_m >= 0.05 && cell_m <= 10.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "cell size must be 0.05..10 m");
  }
  if (!(device_height_m >= 0.0 && device_height_m <= 10.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "device height must be 0..10 m");
  }
  if (max_cells == 0) return MakeError(ErrorCode::kInvalidArgument, "max cells must be positive");
  return Ok();
}

Result<GridMap> GridMap::Build(const Site& site, const GridOptions& options) {
  RTTLOC_RETURN_IF_ERROR(options.Validate());
  GridMap map;
  map.cell_m_ = options.cell_m;
  map.origin_ = site.bounds_min;
  const Eigen::Vector2d extent = site.bounds_max - site.bounds_min;
  const double nx = std::ceil(extent.x() / options.cell_m - 1e-9);
  const double ny = std::ceil(extent.y() / options.cell_m - 1e-9);
  const double cells = nx * ny * static_cast<double>(site.floors.size());
  if (nx < 1 || ny < 1 || cells > static_cast<double>(options.max_cells) || nx > 60000 ||
      ny > 60000) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "site '" + site.name + "' needs " + std::to_string(static_cast<long>(cells)) +
                         " cells at " + std::to_string(options.cell_m) +
                         " m, more than the limit of " + std::to_string(options.max_cells) +
                         " (use larger cells)");
  }
  map.nx_ = static_cast<int>(nx);
  map.ny_ = static_cast<int>(ny);
  for (const Floor& floor : site.floors) {
    map.level_ids_.push_back(floor.level);
    map.device_z_m_.push_back(floor.z_m + options.device_height_m);
  }
  const size_t total = static_cast<size_t>(cells);
  map.free_.assign(total, 1);
  map.east_closed_.assign(total, 0);
  map.north_closed_.assign(total, 0);
  map.BlockObstacles(site);
  map.CloseWallEdges(site);
  map.free_count_ = static_cast<size_t>(std::count(map.free_.begin(), map.free_.end(), 1));
  if (map.free_count_ == 0) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "site '" + site.name + "': obstacles cover every cell of the grid");
  }
  return map;
}

int GridMap::LevelIndex(int level_id) const {
  for (size_t i = 0; i < level_ids_.size(); ++i) {
    if (level_ids_[i] == level_id) return static_cast<int>(i);
  }
  return -1;
}

Eigen::Vector2i GridMap::CellOf(const Eigen::Vector2d& point_m) const {
  const Eigen::Vector2d local = (point_m - origin_) / cell_m_;
  const int ix = std::clamp(static_cast<int>(std::floor(local.x())), 0, nx_ - 1);
  const int iy = std::clamp(static_cast<int>(std::floor(local.y())), 0, ny_ - 1);
  return {ix, iy};
}

void GridMap::BlockObstacles(const Site& site) {
  for (const Obstacle& obstacle : site.obstacles) {
    const int level = LevelIndex(obstacle.level);
    Eigen::Vector2d low = obstacle.polygon[0], high = obstacle.polygon[0];
    for (const auto& vertex : obstacle.polygon) {
      low = low.cwiseMin(vertex);
      high = high.cwiseMax(vertex);
    }
    const Eigen::Vector2i first = CellOf(low), last = CellOf(high);
    for (int iy = first.y(); iy <= last.y(); ++iy) {
      for (int ix = first.x(); ix <= last.x(); ++ix) {
        if (PointInPolygon({CellX(ix), CellY(iy)}, obstacle.polygon))
          free_[Index(level, iy, ix)] = 0;
      }
    }
  }
}

void GridMap::CloseWallEdges(const Site& site) {
  for (const Wall& wall : site.walls) {
    const int level = LevelIndex(wall.level);
    const Eigen::Vector2i first = CellOf(wall.from.cwiseMin(wall.to));
    const Eigen::Vector2i last = CellOf(wall.from.cwiseMax(wall.to));
    for (int iy = std::max(0, first.y() - 1); iy <= std::min(ny_ - 1, last.y() + 1); ++iy) {
      for (int ix = std::max(0, first.x() - 1); ix <= std::min(nx_ - 1, last.x() + 1); ++ix) {
        const Eigen::Vector2d centre(CellX(ix), CellY(iy));
        const size_t index = Index(level, iy, ix);
        if (ix + 1 < nx_ &&
            SegmentsIntersect(centre, {CellX(ix + 1), centre.y()}, wall.from, wall.to)) {
          east_closed_[index] = 1;
        }
        if (iy + 1 < ny_ &&
            SegmentsIntersect(centre, {centre.x(), CellY(iy + 1)}, wall.from, wall.to)) {
          north_closed_[index] = 1;
        }
      }
    }
  }
}

std::vector<double> FreeCellDistanceHistogram(const GridMap& map, const Eigen::Vector3d& point_m,
                                              double bin_m) {
  std::vector<double> counts;
  for (int level = 0; level < map.level_count(); ++level) {
    for (int iy = 0; iy < map.ny(); ++iy) {
      for (int ix = 0; ix < map.nx(); ++ix) {
        if (!map.IsFree(map.Index(level, iy, ix))) continue;
        const double d_m =
            (Eigen::Vector3d(map.CellX(ix), map.CellY(iy), map.DeviceZ(level)) - point_m).norm();
        const size_t bin = static_cast<size_t>(d_m / bin_m);
        if (bin >= counts.size()) counts.resize(bin + 1, 0.0);
        counts[bin] += 1.0;
      }
    }
  }
  return counts;
}

std::vector<Eigen::Vector3d> FreeFloorLattice(const GridMap& map, double spacing_m) {
  std::vector<Eigen::Vector3d> points_m;
  for (int stride : {std::max(1, static_cast<int>(std::lround(spacing_m / map.cell_m()))), 1}) {
    for (int level = 0; level < map.level_count(); ++level) {
      for (int iy = stride / 2; iy < map.ny(); iy += stride) {
        for (int ix = stride / 2; ix < map.nx(); ix += stride) {
          if (map.IsFree(map.Index(level, iy, ix))) {
            points_m.emplace_back(map.CellX(ix), map.CellY(iy), map.DeviceZ(level));
          }
        }
      }
    }
    if (!points_m.empty()) break;
  }
  return points_m;
}

}  // namespace rttloc::core
