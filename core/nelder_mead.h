// Derivative-free minimisation (Nelder and Mead 1965, with the standard reflection, expansion,
// contraction and shrink coefficients 1, 2, 1/2, 1/2), for fitting a few model parameters by
// maximum likelihood.
#ifndef RTTLOC_CORE_NELDER_MEAD_H_
#define RTTLOC_CORE_NELDER_MEAD_H_

#include <Eigen/Core>
#include <functional>

namespace rttloc::core {

struct NelderMeadOptions {
  int max_evaluations = 4000;
  double tolerance = 1e-7;  // stop when the simplex's values differ by less than this
};

struct NelderMeadResult {
  Eigen::VectorXd x;
  double value = 0.0;
  int evaluations = 0;
  bool converged = false;
};

// One-dimensional minimum of f on [low, high]: a scan every `coarse_step` (robust to side minima,
// such as an outlier's bump in a likelihood), then golden-section search around the best point.
double MinimizeScan(const std::function<double(double)>& f, double low, double high,
                    double coarse_step);

// Minimises f from `start`, with an initial simplex of `step` along each axis.
NelderMeadResult MinimizeNelderMead(const std::function<double(const Eigen::VectorXd&)>& f,
                                    const Eigen::VectorXd& start, const Eigen::VectorXd& step,
                                    const NelderMeadOptions& options = {});

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_NELDER_MEAD_H_
