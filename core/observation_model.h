// Observation models p(y | x): the density of an offset-corrected range y given the true 3-D
// distance x, both in metres (Horn 2022 sec. 6-7). Every model mixes in a uniform outlier floor so
// that one wild range cannot zero the cell the device is really in.
#ifndef RTTLOC_CORE_OBSERVATION_MODEL_H_
#define RTTLOC_CORE_OBSERVATION_MODEL_H_

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/result.h"

namespace rttloc::core {

class ObservationModel {
 public:
  virtual ~ObservationModel() = default;
  // p(y | x) in 1/m, outlier floor included.
  virtual double Density(double y_m, double x_m) const = 0;
  virtual std::string Describe() const = 0;
  // out[k] = Density(y_m, k * step_m): the rate vector of Horn 2022 sec. 6 before normalisation.
  // Models override it to reuse terms that depend on the distance only.
  virtual void Tabulate(double y_m, double step_m, std::span<float> out) const;
};

// Uniform outlier floor: with probability `weight` a range is anywhere in [0, span_m].
struct OutlierFloor {
  double weight = 0.02;
  double span_m = 200.0;
  double Density() const { return weight / span_m; }
};

// One-sided RTT in a cluttered store, Horn 2022 eq. 2-4, with the paper's fitted parameters.
struct OneSidedModelParams {
  double x0_m = 5.5;           // closest approach (the paper's APs hang 6.5 m up)
  double alpha_per_m = 0.043;  // 1 / (x_m - x0), x_m = 30 m where the mean ratio peaks
  double amplitude = 2.23;     // A = e (f(x_m) - 1), f(x_m) = 1.82
  double sigma0_m = 4.0;
  double sigma_slope = 0.55;  // m, dimensionless slope of the sd's linear part
  double beta_per_m = 0.015;  // 1 / lambda, lambda = 66 m
  OutlierFloor outliers;

  Result<void> Validate() const;
};

// mu(x) = x (1 + A alpha (x - x0) e^{-alpha (x - x0)}) for x >= x0 (eq. 2); below x0, where the
// paper has no data and eq. 2 would put the mean below the true distance, the mean ratio is 1.
double OneSidedMean(const OneSidedModelParams& params, double x_m);
// sigma(x) = (s0 + m (x - x0)) e^{-beta (x - x0)} for x >= x0 (eq. 3); s0 below x0.
double OneSidedSigma(const OneSidedModelParams& params, double x_m);

class OneSidedModel final : public ObservationModel {
 public:
  explicit OneSidedModel(const OneSidedModelParams& params) : params_(params) {}
  // Gaussian of eq. 4 mixed with the outlier floor.
  double Density(double y_m, double x_m) const override;
  std::string Describe() const override;
  void Tabulate(double y_m, double step_m, std::span<float> out) const override;
  const OneSidedModelParams& params() const { return params_; }

 private:
  OneSidedModelParams params_;
  // mu(x_k), 1/sigma(x_k) for the last (step, size) tabulated: the same for every range.
  mutable double cached_step_m_ = 0.0;
  mutable std::vector<double> cached_mean_m_, cached_inverse_sigma_;
};

// Two-sided RTT: Horn's "double exponential" on the ratio of range to distance, flat-topped between
// ratio_left and ratio_right, with a fast exponential fall to the left and a slow one to the right:
//   f(rho) = 1 / (1 + exp(-(rho - ratio_left) / width_left) + exp((rho - ratio_right) /
//   width_right)) rho = 1 + (y - x) / x_s,  x_s = sqrt(x^2 + soft_m^2),  p(y | x) = f(rho) / (x_s
//   Z),
// Z the integral of f. With soft_m = 0, rho = y / x exactly (Horn's ratio). soft_m > 0 makes the
// spread absolute near an AP, where a ratio is ill-defined and a fixed error floor dominates.
// The defaults are fitted on data/rtt-walks (docs/models.md says how).
struct TwoSidedModelParams {
  double ratio_left = 1.0;
  double width_left = 0.01877;
  double ratio_right = 1.007;
  double width_right = 0.09012;
  double soft_m = 11.81;
  OutlierFloor outliers{0.003116, 200.0};

  Result<void> Validate() const;
};

class TwoSidedRatioModel final : public ObservationModel {
 public:
  explicit TwoSidedRatioModel(const TwoSidedModelParams& params);
  double Density(double y_m, double x_m) const override;
  std::string Describe() const override;
  void Tabulate(double y_m, double step_m, std::span<float> out) const override;
  const TwoSidedModelParams& params() const { return params_; }
  // The unnormalised flat-topped shape f(rho).
  double Shape(double ratio) const;

 private:
  TwoSidedModelParams params_;
  double inverse_normaliser_;  // 1 / Z
  mutable double cached_step_m_ = 0.0;
  mutable std::vector<double> cached_inverse_scale_;  // 1 / x_s at x_k
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_OBSERVATION_MODEL_H_
