#include "core/rssi_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace rttloc::core {

Result<void> RssiModelParams::Validate() const {
  for (double p0 : {p0_2g4_dbm, p0_5g_dbm, p0_6g_dbm}) {
    if (!(p0 >= -120.0 && p0 <= 40.0)) {
      return MakeError(ErrorCode::kInvalidArgument, "RSSI P0 must be -120..40 dBm");
    }
  }
  if (!(exponent >= 1.0 && exponent <= 8.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "path-loss exponent must be 1..8");
  }
  if (!(shadow_sd_db >= 0.5 && shadow_sd_db <= 30.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "shadowing sd must be 0.5..30 dB");
  }
  if (!(outlier_weight >= 0.0 && outlier_weight < 1.0) || !(outlier_span_db >= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "RSSI outlier weight must be 0..1 and its span at least 1 dB");
  }
  return Ok();
}

double RssiModelParams::PriorP0(BandFamily family) const {
  switch (family) {
    case BandFamily::k2g4:
      return p0_2g4_dbm;
    case BandFamily::k5g:
      return p0_5g_dbm;
    case BandFamily::k6g:
      return p0_6g_dbm;
  }
  return p0_5g_dbm;
}

double RssiMeanDbm(double p0_dbm, double exponent, double distance_m) {
  return p0_dbm - 10.0 * exponent * std::log10(std::max(distance_m, 1.0));
}

namespace {

double GaussianWithFloor(const RssiModelParams& params, double residual_db, double sd_db) {
  const double z = residual_db / sd_db;
  const double gaussian = std::exp(-0.5 * z * z) / (sd_db * std::sqrt(2.0 * std::numbers::pi));
  return (1.0 - params.outlier_weight) * gaussian + params.outlier_weight / params.outlier_span_db;
}

}  // namespace

double RssiModel::Density(double level_dbm, double distance_m, double p0_dbm,
                          double p0_sd_db) const {
  const double sd = std::sqrt(params_.shadow_sd_db * params_.shadow_sd_db + p0_sd_db * p0_sd_db);
  return GaussianWithFloor(params_, level_dbm - RssiMeanDbm(p0_dbm, params_.exponent, distance_m),
                           sd);
}

double RssiModel::DensityAroundMean(double level_dbm, double mean_dbm) const {
  return GaussianWithFloor(params_, level_dbm - mean_dbm, params_.shadow_sd_db);
}

void RssiModel::Tabulate(double level_dbm, double p0_dbm, double p0_sd_db, double step_m,
                         std::span<float> out) const {
  for (size_t k = 0; k < out.size(); ++k) {
    out[k] =
        static_cast<float>(Density(level_dbm, static_cast<double>(k) * step_m, p0_dbm, p0_sd_db));
  }
}

RateVector BuildRssiRateVector(const RssiModel& model, double level_dbm, double p0_dbm,
                               double p0_sd_db, const Eigen::Vector3d& ap_position_m,
                               double max_distance_m, double step_m, double exponent) {
  RateVector rate = SizedRateVector(ap_position_m, max_distance_m, step_m);
  model.Tabulate(level_dbm, p0_dbm, p0_sd_db, step_m, rate.values);
  ScaleToPeak(rate, exponent);
  return rate;
}

}  // namespace rttloc::core
