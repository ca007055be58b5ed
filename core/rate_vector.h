// Rate vectors (Horn 2022 sec. 6): for one range y to one AP, r_y(x_k) = p(y | x_k) tabulated once
// on equispaced distances x_k = k * step; each grid cell then looks up its 3-D distance to the AP
// and interpolates linearly, so no transcendental function is evaluated per cell.
#ifndef RTTLOC_CORE_RATE_VECTOR_H_
#define RTTLOC_CORE_RATE_VECTOR_H_

#include <Eigen/Core>
#include <vector>

#include "core/observation_model.h"

namespace rttloc::core {

struct CellScale;

struct RateVector {
  Eigen::Vector3d ap_position_m = Eigen::Vector3d::Zero();  // absolute
  double step_m = 0.1;
  std::vector<float> values;  // r(k * step), scaled so that the largest is 1; at least 2 entries
  // When set, the distance of a cell on the scale's level is first multiplied by that cell's
  // factor (a scan level's wall and obstacle losses, core/crossing_loss.h).
  const CellScale* cell_scale = nullptr;

  // Linear interpolation at distance d; beyond the table, its last value.
  float At(double distance_m) const;
};

// Tabulates `model` for corrected range `y_m` on [0, max_distance_m] (one step past it, so every
// cell whose distance is at most max_distance_m interpolates between two entries).
// `exponent` (0, 1] tempers the likelihood, r^exponent, for ranges whose errors are correlated with
// those of earlier epochs (docs/models.md). `offset_sd_m` > 0 says the offset subtracted from y is
// itself uncertain (a learned one still settling): the likelihood is then averaged over offsets
// ~ N(0, offset_sd_m^2) around it (7-point Gauss-Hermite), which widens it.
RateVector BuildRateVector(const ObservationModel& model, double y_m,
                           const Eigen::Vector3d& ap_position_m, double max_distance_m,
                           double step_m, double exponent = 1.0, double offset_sd_m = 0.0);

// The two halves every likelihood over distance shares (BuildRateVector, the RSSI model's): a
// vector with room for [0, max_distance_m] and one step past it, and, once tabulated, the values
// scaled to a peak of 1 and tempered by `exponent` (all 1, no information, if none is positive).
RateVector SizedRateVector(const Eigen::Vector3d& ap_position_m, double max_distance_m,
                           double step_m);
void ScaleToPeak(RateVector& rate, double exponent);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_RATE_VECTOR_H_
