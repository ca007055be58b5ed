#include "core/sim/range_model.h"

#include <algorithm>
#include <cmath>

namespace rttloc::core {

double ExcessMarginal::At(double z) const { return shift + std::exp(log_mean + log_sd * z); }

double ExcessMarginal::Mean() const { return shift + std::exp(log_mean + 0.5 * log_sd * log_sd); }

double ExcessMarginal::Sd() const {
  const double s2 = log_sd * log_sd;
  return std::exp(log_mean + 0.5 * s2) * std::sqrt(std::expm1(s2));
}

ExcessMarginal OneSidedExcess(const OneSidedRangeParams& params, double x_m) {
  const double x = std::max(x_m, 1.0);
  double mean_excess = PaperOneSidedMeanM(params, x) / x - 1.0;
  // The floor is for the near side of eq. 2's peak only; far away the excess really is small.
  if (x < params.paper.x0_m + 1.0 / params.paper.alpha_per_m) {
    mean_excess = std::max(mean_excess, params.min_mean_excess);
  }
  const double sd_m = PaperOneSidedSdM(params, x);
  const double excess_var_m2 =
      std::max(sd_m * sd_m - params.budget_noise_sd_m * params.budget_noise_sd_m, 0.0);
  ExcessMarginal marginal;
  marginal.shift = params.min_ratio - 1.0;
  // Moments of the lognormal part G = E - shift.
  const double g_mean = mean_excess - marginal.shift;
  const double g_sd =
      std::clamp(std::sqrt(excess_var_m2) / x, 1e-3 * g_mean, params.max_excess_cv * g_mean);
  const double cv = g_sd / g_mean;
  const double s2 = std::log1p(cv * cv);
  marginal.log_sd = std::sqrt(s2);
  marginal.log_mean = std::log(g_mean) - 0.5 * s2;
  return marginal;
}

double OneSidedCleanRangeM(const OneSidedRangeParams& params, double x_m, double z) {
  return x_m * (1.0 + OneSidedExcess(params, x_m).At(z));
}

double SimOneSidedMeanM(const OneSidedRangeParams& params, double x_m) {
  return x_m * (1.0 + OneSidedExcess(params, x_m).Mean());
}

double SimOneSidedSdM(const OneSidedRangeParams& params, double x_m, double noise_sd_m) {
  const double excess_sd_m = x_m * OneSidedExcess(params, x_m).Sd();
  return std::sqrt(excess_sd_m * excess_sd_m + noise_sd_m * noise_sd_m);
}

TwoSidedRatioSampler::TwoSidedRatioSampler(const TwoSidedRangeParams& params) : params_(params) {
  ratio_min_ = params.ratio_left - 20.0 * params.width_left;
  const double ratio_max = params.ratio_right + 30.0 * params.width_right;
  constexpr int kSteps = 4000;
  step_ = (ratio_max - ratio_min_) / kSteps;
  cdf_.assign(kSteps + 1, 0.0);
  for (int k = 1; k <= kSteps; ++k) {
    const double a = Shape(ratio_min_ + (k - 1) * step_);
    const double b = Shape(ratio_min_ + k * step_);
    cdf_[k] = cdf_[k - 1] + 0.5 * (a + b) * step_;
  }
  const double total = cdf_.back();
  for (double& value : cdf_) value /= total;
}

double TwoSidedRatioSampler::Shape(double ratio) const {
  return 1.0 / (std::exp(-(ratio - params_.ratio_left) / params_.width_left) +
                std::exp((ratio - params_.ratio_right) / params_.width_right));
}

double TwoSidedRatioSampler::Ratio(double z) const {
  const double u = std::clamp(StandardNormalCdf(z), 0.0, 1.0);
  const auto it = std::lower_bound(cdf_.begin(), cdf_.end(), u);
  if (it == cdf_.begin()) return ratio_min_;
  if (it == cdf_.end()) return ratio_min_ + (cdf_.size() - 1) * step_;
  const size_t k = static_cast<size_t>(it - cdf_.begin());
  const double below = cdf_[k - 1];
  const double above = cdf_[k];
  const double fraction = above > below ? (u - below) / (above - below) : 0.0;
  return ratio_min_ + (static_cast<double>(k - 1) + fraction) * step_;
}

double AttemptNoiseSdM(int bw_mhz) {
  if (bw_mhz >= 160) return 0.35;
  if (bw_mhz >= 80) return 0.6;
  if (bw_mhz >= 40) return 1.1;
  return 2.0;
}

double StandardNormalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

}  // namespace rttloc::core
