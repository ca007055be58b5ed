#include "core/multilateration.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace rttloc::core {
namespace {

// Below this spread (m) AP positions count as one point; below this ratio of the minor to the major
// principal spread they count as one line (the fix would have a mirror ambiguity).
constexpr double kMinApSpreadM = 1e-3;
constexpr double kMinSpreadRatio = 1e-4;
constexpr double kInlierSigmas = 3.0;
constexpr double kInitialLambda = 1e-3;
constexpr double kMaxLambda = 1e12;
constexpr double kStepToleranceM = 1e-10;

double Rho(RobustLoss loss, double scale, double z) {
  switch (loss) {
    case RobustLoss::kNone:
      return 0.5 * z * z;
    case RobustLoss::kHuber: {
      const double a = std::fabs(z);
      return a <= scale ? 0.5 * z * z : scale * a - 0.5 * scale * scale;
    }
    case RobustLoss::kSoftL1: {
      const double u = z / scale;
      return scale * scale * (std::sqrt(1.0 + u * u) - 1.0);
    }
  }
  return 0.5 * z * z;
}

// psi(z) / z: the IRLS weight that makes J^T W r the exact gradient of sum rho.
double IrlsWeight(RobustLoss loss, double scale, double z) {
  switch (loss) {
    case RobustLoss::kNone:
      return 1.0;
    case RobustLoss::kHuber: {
      const double a = std::fabs(z);
      return a <= scale ? 1.0 : scale / a;
    }
    case RobustLoss::kSoftL1: {
      const double u = z / scale;
      return 1.0 / std::sqrt(1.0 + u * u);
    }
  }
  return 1.0;
}

bool AllFinite(const Eigen::Vector3d& v) { return v.allFinite(); }

class Problem {
 public:
  Problem(const std::vector<RangeObservation>& observations, const MultilaterationOptions& options)
      : observations_(observations), options_(options) {}

  Eigen::Vector2d Clamp(const Eigen::Vector2d& p) const {
    return p.cwiseMax(options_.bounds_min).cwiseMin(options_.bounds_max);
  }

  double Residual(const Eigen::Vector2d& p, size_t i, double* distance_m) const {
    const RangeObservation& o = observations_[i];
    const double dx = p.x() - o.ap_position_m.x();
    const double dy = p.y() - o.ap_position_m.y();
    const double dz = options_.device_z_m - o.ap_position_m.z();
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (distance_m != nullptr) *distance_m = d;
    return d - o.range_m;
  }

  double Cost(const Eigen::Vector2d& p) const {
    double cost = 0.0;
    for (size_t i = 0; i < observations_.size(); ++i) {
      const double z = Residual(p, i, nullptr) / observations_[i].sigma_m;
      cost += Rho(options_.loss, options_.loss_scale, z);
    }
    return cost;
  }

  // Normal matrix J^T W J and gradient J^T W r at p, with IRLS weights evaluated at p.
  void Linearise(const Eigen::Vector2d& p, Eigen::Matrix2d* normal, Eigen::Vector2d* gradient,
                 double* weighted_square_sum) const {
    normal->setZero();
    gradient->setZero();
    *weighted_square_sum = 0.0;
    for (size_t i = 0; i < observations_.size(); ++i) {
      const RangeObservation& o = observations_[i];
      double d = 0.0;
      const double r = Residual(p, i, &d);
      const double z = r / o.sigma_m;
      const double w = IrlsWeight(options_.loss, options_.loss_scale, z) / (o.sigma_m * o.sigma_m);
      // At zero distance the range's gradient is undefined; the row then carries no direction.
      Eigen::Vector2d j = Eigen::Vector2d::Zero();
      if (d > 0.0) j = (p - o.ap_position_m.head<2>()) / d;
      *normal += w * j * j.transpose();
      *gradient += w * r * j;
      *weighted_square_sum += w * r * r;
    }
  }

  struct Solution {
    Eigen::Vector2d position_m;
    double cost;
    int iterations;
  };

  Solution Solve(const Eigen::Vector2d& start) const {
    Eigen::Vector2d p = Clamp(start);
    double cost = Cost(p);
    double lambda = kInitialLambda;
    int iterations = 0;
    while (iterations < options_.max_iterations && cost > 0.0) {
      ++iterations;
      Eigen::Matrix2d normal;
      Eigen::Vector2d gradient;
      double unused = 0.0;
      Linearise(p, &normal, &gradient, &unused);
      // Marquardt's scaling by diag(J^T W J), floored so that a zero column still gets damped.
      const double floor = 1e-12 * std::max(normal.trace(), 1e-300);
      const Eigen::Vector2d damping = normal.diagonal().cwiseMax(floor);
      bool accepted = false;
      Eigen::Vector2d next = p;
      double next_cost = cost;
      // Active set: a coordinate on a bound whose descent direction points outside stays fixed,
      // and the step is solved in the free coordinates only (projected Newton).
      Eigen::Vector2d free = Eigen::Vector2d::Ones();
      for (int k = 0; k < 2; ++k) {
        if ((p(k) <= options_.bounds_min(k) && gradient(k) > 0.0) ||
            (p(k) >= options_.bounds_max(k) && gradient(k) < 0.0)) {
          free(k) = 0.0;
        }
      }
      if (free.isZero()) break;  // a corner with the descent direction outside: a KKT point
      while (lambda <= kMaxLambda) {
        Eigen::Matrix2d a = free.asDiagonal() * normal * free.asDiagonal();
        a.diagonal() += lambda * damping.cwiseProduct(free) + (Eigen::Vector2d::Ones() - free);
        const Eigen::Vector2d step = a.ldlt().solve(-gradient.cwiseProduct(free));
        if (step.allFinite()) {
          next = Clamp(p + step);
          next_cost = Cost(next);
          if (next_cost < cost) {
            accepted = true;
            break;
          }
        }
        lambda *= 10.0;
      }
      if (!accepted) break;  // no step lowers the cost: a (bound-constrained) minimum
      const double moved_m = (next - p).norm();
      p = next;
      cost = next_cost;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (moved_m < kStepToleranceM * (1.0 + p.norm())) break;
    }
    return {p, cost, iterations};
  }

  size_t size() const { return observations_.size(); }

 private:
  const std::vector<RangeObservation>& observations_;
  const MultilaterationOptions& options_;
};

std::string Number(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

Result<void> ValidateObservations(const std::vector<RangeObservation>& observations) {
  if (observations.size() < 3) {
    return MakeError(ErrorCode::kInvalidArgument, "multilateration needs at least 3 ranges, got " +
                                                      std::to_string(observations.size()));
  }
  for (size_t i = 0; i < observations.size(); ++i) {
    const RangeObservation& o = observations[i];
    const std::string where = "observation " + std::to_string(i) + ": ";
    if (!AllFinite(o.ap_position_m)) {
      return MakeError(ErrorCode::kInvalidArgument, where + "AP position is not finite");
    }
    if (!std::isfinite(o.range_m)) {
      return MakeError(ErrorCode::kInvalidArgument,
                       where + "range_m is not finite (" + Number(o.range_m) + ")");
    }
    if (!std::isfinite(o.sigma_m) || o.sigma_m <= 0.0) {
      return MakeError(
          ErrorCode::kInvalidArgument,
          where + "sigma_m must be positive and finite (got " + Number(o.sigma_m) + ")");
    }
  }
  return Ok();
}

// Collinear or coincident APs leave the 2-D fix ambiguous (a mirror image or a whole circle).
Result<void> CheckGeometry(const std::vector<RangeObservation>& observations) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const RangeObservation& o : observations) mean += o.ap_position_m.head<2>();
  mean /= static_cast<double>(observations.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const RangeObservation& o : observations) {
    const Eigen::Vector2d d = o.ap_position_m.head<2>() - mean;
    scatter += d * d.transpose();
  }
  scatter /= static_cast<double>(observations.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(scatter, Eigen::EigenvaluesOnly);
  const double major_m = std::sqrt(std::max(eigen.eigenvalues()(1), 0.0));
  const double minor_m = std::sqrt(std::max(eigen.eigenvalues()(0), 0.0));
  if (major_m < kMinApSpreadM) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "degenerate geometry: all APs are at one x-y position");
  }
  if (minor_m < kMinSpreadRatio * major_m) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "degenerate geometry: the APs are collinear in x-y (mirror ambiguity)");
  }
  return Ok();
}

}  // namespace

std::string_view RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kSoftL1:
      return "soft_l1";
  }
  return "none";
}

Result<RobustLoss> ParseRobustLoss(std::string_view name) {
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kSoftL1}) {
    if (name == RobustLossName(loss)) return loss;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown robust loss '" + std::string(name) + "' (want none, huber or soft_l1)");
}

Result<void> MultilaterationOptions::Validate() const {
  if (!std::isfinite(loss_scale) || loss_scale <= 0.0) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "loss_scale must be positive and finite (got " + Number(loss_scale) + ")");
  }
  if (bounds_min.hasNaN() || bounds_max.hasNaN()) {
    return MakeError(ErrorCode::kInvalidArgument, "bounds must not be NaN");
  }
  if (!(bounds_min.array() < bounds_max.array()).all()) {
    return MakeError(ErrorCode::kInvalidArgument, "bounds_min must be below bounds_max in x and y");
  }
  if (!std::isfinite(device_z_m)) {
    return MakeError(ErrorCode::kInvalidArgument, "device_z_m is not finite");
  }
  if (max_iterations < 1) {
    return MakeError(ErrorCode::kInvalidArgument, "max_iterations must be at least 1 (got " +
                                                      std::to_string(max_iterations) + ")");
  }
  return Ok();
}

MultilaterationOptions OptionsForSite(const Site& site, int level, double device_height_m,
                                      RobustLoss loss) {
  MultilaterationOptions options;
  options.loss = loss;
  options.bounds_min = site.bounds_min;
  options.bounds_max = site.bounds_max;
  options.device_z_m = site.AbsoluteZ(level, device_height_m);
  return options;
}

Result<MultilaterationFix> Multilaterate(const std::vector<RangeObservation>& observations,
                                         const std::optional<Eigen::Vector2d>& initial_guess,
                                         const MultilaterationOptions& options) {
  RTTLOC_RETURN_IF_ERROR(options.Validate());
  RTTLOC_RETURN_IF_ERROR(ValidateObservations(observations));
  RTTLOC_RETURN_IF_ERROR(CheckGeometry(observations));
  if (initial_guess.has_value() && !initial_guess->allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "initial guess is not finite");
  }
  const Problem problem(observations, options);

  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  double weight_sum = 0.0;
  Eigen::Vector2d box_min = observations[0].ap_position_m.head<2>();
  Eigen::Vector2d box_max = box_min;
  for (const RangeObservation& o : observations) {
    const double w = 1.0 / (o.sigma_m * o.sigma_m);
    centroid += w * o.ap_position_m.head<2>();
    weight_sum += w;
    box_min = box_min.cwiseMin(o.ap_position_m.head<2>());
    box_max = box_max.cwiseMax(o.ap_position_m.head<2>());
  }
  centroid /= weight_sum;

  std::vector<Eigen::Vector2d> starts;
  if (initial_guess.has_value()) starts.push_back(*initial_guess);
  if (options.multi_start || starts.empty()) starts.push_back(centroid);
  if (options.multi_start) {
    const Eigen::Vector2d corners[] = {
        box_min, {box_max.x(), box_min.y()}, box_max, {box_min.x(), box_max.y()}};
    for (const Eigen::Vector2d& corner : corners) starts.push_back(0.5 * (centroid + corner));
    for (const Eigen::Vector2d& corner : corners) starts.push_back(corner);
  }

  std::vector<Eigen::Vector2d> tried;
  std::optional<Problem::Solution> best;
  for (const Eigen::Vector2d& start : starts) {
    const Eigen::Vector2d clamped = problem.Clamp(start);
    const bool seen = std::any_of(tried.begin(), tried.end(), [&](const Eigen::Vector2d& t) {
      return (t - clamped).norm() < 1e-9;
    });
    if (seen) continue;
    tried.push_back(clamped);
    const Problem::Solution solution = problem.Solve(clamped);
    if (!best.has_value() || solution.cost < best->cost) best = solution;
  }

  MultilaterationFix fix;
  fix.position_m = best->position_m;
  fix.iterations = best->iterations;
  fix.cost = best->cost;
  fix.used = static_cast<int>(observations.size());
  double square_sum = 0.0;
  for (size_t i = 0; i < observations.size(); ++i) {
    const double r = problem.Residual(fix.position_m, i, nullptr);
    square_sum += r * r;
    if (std::fabs(r) <= kInlierSigmas * observations[i].sigma_m) ++fix.inliers;
  }
  fix.rms_residual_m = std::sqrt(square_sum / static_cast<double>(observations.size()));

  Eigen::Matrix2d normal;
  Eigen::Vector2d gradient;
  double weighted_square_sum = 0.0;
  problem.Linearise(fix.position_m, &normal, &gradient, &weighted_square_sum);
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(normal);
  const double scale = normal.diagonal().maxCoeff();
  if (ldlt.info() != Eigen::Success || !(scale > 0.0) || !ldlt.isPositive() ||
      ldlt.vectorD().minCoeff() <= 1e-12 * scale) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "degenerate geometry: the ranges do not constrain both coordinates");
  }
  const double variance_m2 = weighted_square_sum / static_cast<double>(observations.size() - 2);
  fix.covariance_m2 = variance_m2 * ldlt.solve(Eigen::Matrix2d::Identity());
  if (!fix.covariance_m2.allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "degenerate geometry: covariance is not finite");
  }
  return fix;
}

}  // namespace rttloc::core
