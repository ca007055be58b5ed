#include "core/observation_model.h"

#include <cmath>
#include <cstdio>

namespace rttloc::core {
namespace {

constexpr double kInvSqrt2Pi = 0.3989422804014327;

Result<void> ValidateOutliers(const OutlierFloor& outliers) {
  if (!(outliers.weight >= 0.0 && outliers.weight < 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "outlier weight must be in [0, 1)");
  }
  if (!(outliers.span_m > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "outlier span must be positive");
  }
  return Ok();
}

// Past this many sigmas (or widths) a Gaussian (or exponential) term is below 1e-17 of its peak.
constexpr double kNegligibleZ = 9.0;
constexpr double kNegligibleExponent = 40.0;

}  // namespace

void ObservationModel::Tabulate(double y_m, double step_m, std::span<float> out) const {
  for (size_t k = 0; k < out.size(); ++k) {
    out[k] = static_cast<float>(Density(y_m, static_cast<double>(k) * step_m));
  }
}

Result<void> OneSidedModelParams::Validate() const {
  if (!(x0_m >= 0.0)) return MakeError(ErrorCode::kInvalidArgument, "x0 must be >= 0 m");
  if (!(alpha_per_m > 0.0) || !(beta_per_m >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "alpha must be > 0 and beta >= 0 per metre");
  }
  if (!(sigma0_m > 0.0) || !(sigma_slope >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "sigma0 must be > 0 m and its slope >= 0");
  }
  if (!(amplitude >= 0.0)) return MakeError(ErrorCode::kInvalidArgument, "A must be >= 0");
  return ValidateOutliers(outliers);
}

double OneSidedMean(const OneSidedModelParams& params, double x_m) {
  if (x_m <= params.x0_m) return x_m;
  const double u = params.alpha_per_m * (x_m - params.x0_m);
  return x_m * (1.0 + params.amplitude * u * std::exp(-u));
}

double OneSidedSigma(const OneSidedModelParams& params, double x_m) {
  if (x_m <= params.x0_m) return params.sigma0_m;
  const double dx = x_m - params.x0_m;
  return (params.sigma0_m + params.sigma_slope * dx) * std::exp(-params.beta_per_m * dx);
}

double OneSidedModel::Density(double y_m, double x_m) const {
  const double mean = OneSidedMean(params_, x_m);
  const double sigma = OneSidedSigma(params_, x_m);
  const double z = (y_m - mean) / sigma;
  const double gaussian = kInvSqrt2Pi / sigma * std::exp(-0.5 * z * z);
  return (1.0 - params_.outliers.weight) * gaussian + params_.outliers.Density();
}

void OneSidedModel::Tabulate(double y_m, double step_m, std::span<float> out) const {
  if (cached_step_m_ != step_m || cached_mean_m_.size() < out.size()) {
    cached_step_m_ = step_m;
    cached_mean_m_.resize(out.size());
    cached_inverse_sigma_.resize(out.size());
    for (size_t k = 0; k < out.size(); ++k) {
      const double x_m = static_cast<double>(k) * step_m;
      cached_mean_m_[k] = OneSidedMean(params_, x_m);
      cached_inverse_sigma_[k] = 1.0 / OneSidedSigma(params_, x_m);
    }
  }
  const double floor = params_.outliers.Density();
  const double weight = (1.0 - params_.outliers.weight) * kInvSqrt2Pi;
  for (size_t k = 0; k < out.size(); ++k) {
    const double z = (y_m - cached_mean_m_[k]) * cached_inverse_sigma_[k];
    double density = floor;
    if (std::fabs(z) < kNegligibleZ)
      density += weight * cached_inverse_sigma_[k] * std::exp(-0.5 * z * z);
    out[k] = static_cast<float>(density);
  }
}

std::string OneSidedModel::Describe() const {
  char text[200];
  std::snprintf(text, sizeof(text),
                "one-sided Horn 2022 eq. 2-4: x0=%.2f m alpha=%.4f A=%.3f s0=%.2f m m=%.3f "
                "beta=%.4f, outliers %.3f over %.0f m",
                params_.x0_m, params_.alpha_per_m, params_.amplitude, params_.sigma0_m,
                params_.sigma_slope, params_.beta_per_m, params_.outliers.weight,
                params_.outliers.span_m);
  return text;
}

Result<void> TwoSidedModelParams::Validate() const {
  if (!(width_left > 0.0) || !(width_right > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "ratio widths must be positive");
  }
  if (!(ratio_left > 0.0) || !(ratio_right >= ratio_left)) {
    return MakeError(ErrorCode::kInvalidArgument, "want 0 < ratio_left <= ratio_right");
  }
  if (!(soft_m >= 0.0)) return MakeError(ErrorCode::kInvalidArgument, "soft_m must be >= 0");
  return ValidateOutliers(outliers);
}

TwoSidedRatioModel::TwoSidedRatioModel(const TwoSidedModelParams& params) : params_(params) {
  // Z by the trapezoid rule; the integrand decays exponentially on both sides, so integrate to
  // where it is below 1e-12 of its peak.
  const double upper = params_.ratio_right + 40.0 * params_.width_right;
  const double step = std::min(params_.width_left, params_.width_right) / 20.0;
  double integral = 0.0;
  for (double rho = 0.0; rho < upper; rho += step) {
    integral += 0.5 * (Shape(rho) + Shape(rho + step)) * step;
  }
  inverse_normaliser_ = 1.0 / integral;
}

double TwoSidedRatioModel::Shape(double ratio) const {
  const double left = -(ratio - params_.ratio_left) / params_.width_left;
  const double right = (ratio - params_.ratio_right) / params_.width_right;
  if (std::max(left, right) > 700.0) return 0.0;  // exp would overflow; the shape is ~0 there
  return 1.0 / (1.0 + std::exp(left) + std::exp(right));
}

double TwoSidedRatioModel::Density(double y_m, double x_m) const {
  const double scale = std::sqrt(x_m * x_m + params_.soft_m * params_.soft_m);
  double core = 0.0;
  if (scale > 0.0) core = Shape(1.0 + (y_m - x_m) / scale) * inverse_normaliser_ / scale;
  return (1.0 - params_.outliers.weight) * core + params_.outliers.Density();
}

void TwoSidedRatioModel::Tabulate(double y_m, double step_m, std::span<float> out) const {
  if (cached_step_m_ != step_m || cached_inverse_scale_.size() < out.size()) {
    cached_step_m_ = step_m;
    cached_inverse_scale_.resize(out.size());
    for (size_t k = 0; k < out.size(); ++k) {
      const double x_m = static_cast<double>(k) * step_m;
      cached_inverse_scale_[k] = 1.0 / std::sqrt(x_m * x_m + params_.soft_m * params_.soft_m);
    }
  }
  const double floor = params_.outliers.Density();
  const double weight = (1.0 - params_.outliers.weight) * inverse_normaliser_;
  // Outside [lowest, highest] both exponentials of the shape are negligible.
  const double lowest = params_.ratio_left - kNegligibleExponent * params_.width_left;
  const double highest = params_.ratio_right + kNegligibleExponent * params_.width_right;
  for (size_t k = 0; k < out.size(); ++k) {
    const double inverse_scale = cached_inverse_scale_[k];
    const double ratio = 1.0 + (y_m - static_cast<double>(k) * step_m) * inverse_scale;
    double density = floor;
    if (std::isfinite(inverse_scale) && ratio > lowest && ratio < highest) {
      density += weight * Shape(ratio) * inverse_scale;
    }
    out[k] = static_cast<float>(density);
  }
}

std::string TwoSidedRatioModel::Describe() const {
  char text[200];
  std::snprintf(text, sizeof(text),
                "two-sided ratio double exponential: flat %.3f..%.3f, widths %.4f/%.4f, soft "
                "%.2f m, outliers %.3f over %.0f m",
                params_.ratio_left, params_.ratio_right, params_.width_left, params_.width_right,
                params_.soft_m, params_.outliers.weight, params_.outliers.span_m);
  return text;
}

}  // namespace rttloc::core
