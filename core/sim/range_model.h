// How the simulator turns a true distance into a reported range (docs/simulator.md).
//
// One-sided: y = x (1 + E) + noise, where y is the reported range minus the offset and x the true
// 3-D distance. The NLOS excess ratio E is position-dependent: E = shift + exp(m(x) + s(x) z),
// z a smooth standard-normal field over the floor (random_field.h), a shifted lognormal chosen per
// distance so that the mean of y follows Horn 2022 eq. 2 and its sd eq. 3 (with the burst noise
// budgeted out of eq. 3), while few ratios fall below 1 and the right tail is long (Figure 4).
// Eq. 3's sd cannot be had with a mean ratio near 1 and a right-skewed excess, so close to the AP
// (x below about 10 m) the mean excess is floored and the excess's coefficient of variation capped.
//
// Two-sided: y = x rho + noise, rho drawn through the same field from a flat-topped density
// (Horn's "double exponential", ratios mostly 1.07-1.17 in LOS).
#ifndef RTTLOC_CORE_SIM_RANGE_MODEL_H_
#define RTTLOC_CORE_SIM_RANGE_MODEL_H_

#include <vector>

#include "core/observation_model.h"

namespace rttloc::core {

struct OneSidedRangeParams {
  // Horn 2022 eq. 2-3 with the paper's fitted values: the statistics to reproduce (the filter's
  // one-sided model uses the same equations, core/observation_model.h).
  OneSidedModelParams paper;
  // Shape of the simulated excess.
  double min_ratio = 0.96;          // before noise, no ratio is below this
  double min_mean_excess = 0.10;    // near x0 the mean ratio is at least 1.10 (eq. 2 gives 1.0)
                                    // (only short of eq. 2's peak, x0 + 1/alpha)
  double max_excess_cv = 1.5;       // sd of the lognormal part at most this times its mean
  double budget_noise_sd_m = 1.41;  // burst noise at 20 MHz with 2 attempts, taken out of eq. 3
};

// Eq. 2 and 3 (OneSidedMean, OneSidedSigma) at the parameters' paper values.
inline double PaperOneSidedMeanM(const OneSidedRangeParams& params, double x_m) {
  return OneSidedMean(params.paper, x_m);
}
inline double PaperOneSidedSdM(const OneSidedRangeParams& params, double x_m) {
  return OneSidedSigma(params.paper, x_m);
}

// E = shift + exp(log_mean + log_sd z) for a standard normal z.
struct ExcessMarginal {
  double shift = 0.0;
  double log_mean = 0.0;
  double log_sd = 0.0;

  double At(double z) const;
  double Mean() const;
  double Sd() const;
};

ExcessMarginal OneSidedExcess(const OneSidedRangeParams& params, double x_m);
// x (1 + E(z)): the one-sided range without offset, noise or wall excess.
double OneSidedCleanRangeM(const OneSidedRangeParams& params, double x_m, double z);
// What the simulation's one-sided ranges have on average at distance x, and their sd with burst
// noise of sd `noise_sd_m` added.
double SimOneSidedMeanM(const OneSidedRangeParams& params, double x_m);
double SimOneSidedSdM(const OneSidedRangeParams& params, double x_m, double noise_sd_m);

struct TwoSidedRangeParams {
  double ratio_left = 1.07;
  double ratio_right = 1.17;
  double width_left = 0.01;    // fast fall below ratio_left
  double width_right = 0.035;  // slower fall above ratio_right
};

// Draws the two-sided ratio rho for a standard-normal z by inverting the tabulated CDF of
// f(rho) = 1 / (exp(-(rho - L) / wl) + exp((rho - R) / wr)).
class TwoSidedRatioSampler {
 public:
  explicit TwoSidedRatioSampler(const TwoSidedRangeParams& params = {});
  double Ratio(double z) const;
  double Shape(double ratio) const;

 private:
  TwoSidedRangeParams params_;
  double ratio_min_ = 0.0;
  double step_ = 0.0;
  std::vector<double> cdf_;  // at ratio_min_ + k step_
};

// Per-attempt ranging noise by bandwidth: about 2 m at 20 MHz, falling roughly as 1/bandwidth.
double AttemptNoiseSdM(int bw_mhz);

double StandardNormalCdf(double z);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_RANGE_MODEL_H_
