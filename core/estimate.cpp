#include "core/estimate.h"

#include <algorithm>
#include <cmath>

namespace rttloc::core {
namespace {

constexpr double kAccuracyMass = 0.68;
// A point mass somewhere in a square cell of side c lies within 0.465 c of its centre with
// probability 0.68 (pi r^2 / c^2 = 0.68): the accuracy can never be better than that.
constexpr double kCellAccuracyFactor = 0.465;
constexpr int kBinsPerCell = 8;

}  // namespace

Estimate Estimator::Compute(const GridPosterior& posterior) {
  const GridMap& map = posterior.map();
  const std::span<const float> values = posterior.values();
  Estimate estimate;
  double total = 0.0, sum_x = 0.0, sum_y = 0.0, sum_xx = 0.0, sum_yy = 0.0, sum_xy = 0.0;
  std::vector<double> level_mass(map.level_count(), 0.0);
  float best = -1.0f;
  size_t best_index = 0;
  for (int level = 0; level < map.level_count(); ++level) {
    for (int iy = 0; iy < map.ny(); ++iy) {
      const double y = map.CellY(iy);
      const size_t row = map.Index(level, iy, 0);
      double row_mass = 0.0, row_x = 0.0, row_xx = 0.0;
      for (int ix = 0; ix < map.nx(); ++ix) {
        const float p = values[row + ix];
        if (p > best) best = p, best_index = row + ix;
        const double x = map.CellX(ix);
        row_mass += p;
        row_x += p * x;
        row_xx += p * x * x;
      }
      total += row_mass;
      level_mass[level] += row_mass;
      sum_x += row_x;
      sum_xx += row_xx;
      sum_y += row_mass * y;
      sum_yy += row_mass * y * y;
      sum_xy += row_x * y;
    }
  }
  if (!(total > 0.0)) return estimate;
  const double mean_x = sum_x / total, mean_y = sum_y / total;
  estimate.mean_m = {mean_x, mean_y};
  estimate.covariance_m2 << sum_xx / total - mean_x * mean_x, sum_xy / total - mean_x * mean_y,
      sum_xy / total - mean_x * mean_y, sum_yy / total - mean_y * mean_y;
  const size_t in_level = best_index % map.cells_per_level();
  estimate.mode_m = {map.CellX(static_cast<int>(in_level % map.nx())),
                     map.CellY(static_cast<int>(in_level / map.nx()))};
  const int level_index =
      static_cast<int>(std::max_element(level_mass.begin(), level_mass.end()) - level_mass.begin());
  estimate.level = map.LevelId(level_index);
  estimate.level_probability = level_mass[level_index] / total;
  estimate.z_m = map.DeviceZ(level_index);

  // 68% radius: histogram the mass by distance from the mean, then find where it reaches 68%.
  const double bin_m = map.cell_m() / kBinsPerCell;
  const double extent = std::hypot(map.nx() * map.cell_m(), map.ny() * map.cell_m());
  histogram_.assign(static_cast<size_t>(extent / bin_m) + 2, 0.0);
  for (int level = 0; level < map.level_count(); ++level) {
    for (int iy = 0; iy < map.ny(); ++iy) {
      const double dy = map.CellY(iy) - mean_y;
      const size_t row = map.Index(level, iy, 0);
      for (int ix = 0; ix < map.nx(); ++ix) {
        const float p = values[row + ix];
        if (p == 0.0f) continue;
        const double dx = map.CellX(ix) - mean_x;
        const size_t bin = std::min(histogram_.size() - 1,
                                    static_cast<size_t>(std::sqrt(dx * dx + dy * dy) / bin_m));
        histogram_[bin] += p;
      }
    }
  }
  const double wanted = kAccuracyMass * total;
  double cumulative = 0.0, radius = 0.0;
  for (size_t bin = 0; bin < histogram_.size(); ++bin) {
    if (cumulative + histogram_[bin] >= wanted) {
      const double fraction = histogram_[bin] > 0 ? (wanted - cumulative) / histogram_[bin] : 0.0;
      radius = (static_cast<double>(bin) + fraction) * bin_m;
      break;
    }
    cumulative += histogram_[bin];
  }
  estimate.accuracy_m = std::max(radius, kCellAccuracyFactor * map.cell_m());
  return estimate;
}

}  // namespace rttloc::core
