// Per-epoch multilateration: the "what users would do" baselines that the grid filter (Horn 2022
// sec. 10-11) is compared against. Each epoch's ranges are solved on their own, with no motion
// model: a 2-D weighted nonlinear least-squares fit at the device's height, minimising
//   F(p) = sum_i rho(r_i / sigma_i),  r_i = sqrt(|p - a_i.xy|^2 + (z_dev - a_i.z)^2) - range_i,
// by Levenberg-Marquardt on IRLS weights (w_i = psi(z_i) / z_i), projected onto the bounds.
//   kNone:   rho(z) = z^2 / 2                         (plain weighted least squares, "ls")
//   kHuber:  rho(z) = z^2 / 2 if |z| <= k, else k |z| - k^2 / 2               ("wls")
//   kSoftL1: rho(z) = c^2 (sqrt(1 + (z / c)^2) - 1)                            ("wls")
// docs/baseline.md describes the baselines and why they are a fair comparison.
#ifndef RTTLOC_CORE_MULTILATERATION_H_
#define RTTLOC_CORE_MULTILATERATION_H_

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

#include "core/result.h"
#include "core/site.h"

namespace rttloc::core {

struct RangeObservation {
  Eigen::Vector3d ap_position_m = Eigen::Vector3d::Zero();  // absolute (x, y, z)
  double range_m = 0.0;                                     // offset-corrected range
  double sigma_m = 1.0;                                     // 1-sigma of the range, for weights
};

enum class RobustLoss { kNone, kHuber, kSoftL1 };
std::string_view RobustLossName(RobustLoss loss);  // "none", "huber", "soft_l1"
Result<RobustLoss> ParseRobustLoss(std::string_view name);

struct MultilaterationOptions {
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale = 1.0;  // in units of sigma: Huber's k / soft-L1's scale c
  // The solution is kept inside [bounds_min, bounds_max] (the site's bounds); unbounded by default.
  Eigen::Vector2d bounds_min = Eigen::Vector2d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector2d bounds_max = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  double device_z_m = 1.2;  // absolute height of the device: the solve is 2-D at this height
  int max_iterations = 50;  // per start
  // Also start from the AP centroid and around the APs' bounding box, and keep the lowest cost.
  // Off, only the initial guess (or, without one, the centroid) is tried.
  bool multi_start = true;

  Result<void> Validate() const;
};

// Options with the site's bounds and the device `device_height_m` above the floor of `level`.
MultilaterationOptions OptionsForSite(const Site& site, int level, double device_height_m,
                                      RobustLoss loss = RobustLoss::kHuber);

struct MultilaterationFix {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  // (J^T W J)^-1 at the solution times the residual variance sum(w r^2) / (n - 2).
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();
  int iterations = 0;           // of the start that won
  double rms_residual_m = 0.0;  // sqrt(mean(r_i^2)), unweighted
  int used = 0;                 // observations in the solve (robust weights shrink, never drop)
  int inliers = 0;              // observations with |r_i| <= 3 sigma_i at the solution
  double cost = 0.0;            // F at the solution
};

// Fewer than 3 observations, collinear or coincident AP positions (in x-y), non-finite input or
// a non-positive sigma give kInvalidArgument. Starts from `initial_guess` if given, the weighted AP
// centroid, the corners of the APs' bounding box and the points halfway from the centroid to them
// (all clamped to the bounds), and keeps the start with the lowest cost F.
Result<MultilaterationFix> Multilaterate(const std::vector<RangeObservation>& observations,
                                         const std::optional<Eigen::Vector2d>& initial_guess,
                                         const MultilaterationOptions& options);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_MULTILATERATION_H_
