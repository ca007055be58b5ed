// The position estimate from the grid posterior: mean, mode, covariance and the radius around the
// mean holding 68% of the mass (the "accuracy" GeoClue-style clients expect).
#ifndef RTTLOC_CORE_ESTIMATE_H_
#define RTTLOC_CORE_ESTIMATE_H_

#include <Eigen/Core>
#include <vector>

#include "core/grid_posterior.h"

namespace rttloc::core {

struct Estimate {
  Eigen::Vector2d mean_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d mode_m = Eigen::Vector2d::Zero();  // centre of the most probable cell
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();
  int level = 0;  // site level id with the most mass
  double level_probability = 1.0;
  double z_m = 0.0;         // absolute device height on that level
  double accuracy_m = 0.0;  // 68% radius around the mean, at least the cell's own
};

class Estimator {
 public:
  Estimate Compute(const GridPosterior& posterior);

 private:
  std::vector<double> histogram_;  // mass by distance from the mean
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_ESTIMATE_H_
