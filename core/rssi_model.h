// RSSI observation model: scan signal levels as weak range evidence (DESIGN.md sec. 3, "RSSI").
// Log-distance path loss with log-normal shadowing (Rappaport, "Wireless Communications", eq. 4.68-
// 4.69), for the level L (dBm) a device at 3-D distance d from an AP radio receives:
//
//   L = P0 - 10 n log10(max(d, 1 m) / 1 m) + s,   s ~ N(0, sigma^2)
//   p(L | d) = (1 - w) N(L; mu(d), sigma^2 + sd_P0^2) + w / span      (1/dB)
//
// P0 (dBm) is the mean level at 1 m, n the path-loss exponent, sigma the shadowing (plus fading)
// sd, w and span a uniform outlier floor (a level anywhere in a span of `outlier_span_db`). sd_P0
// is the uncertainty of a learned P0 (core/rssi_calibration.h): averaging the Gaussian over P0 ~
// N(P0, sd_P0^2) widens it exactly like this. The likelihood is tabulated over distances into a
// rate vector (core/rate_vector.h), so it enters the grid update like a range's.
#ifndef RTTLOC_CORE_RSSI_MODEL_H_
#define RTTLOC_CORE_RSSI_MODEL_H_

#include <Eigen/Core>
#include <span>

#include "core/band.h"
#include "core/rate_vector.h"
#include "core/result.h"

namespace rttloc::core {

// Priors. P0 = EIRP - 20 log10(4 pi f d0 / c) at d0 = 1 m: free-space loss 40.0 dB at 2.44 GHz,
// 46.7 dB at 5.5 GHz, 48.0 dB at 6.0 GHz; with 0 dBm this is -40, -46.7, -48 dBm. Real APs' EIRP
// (and the device's antenna) are unknown, so P0 is learned per AP and band (rssi_calibration.h)
// from this start. n = 3 is the usual indoor value (2 in free space, 2.2-3.5 in offices and
// stores); sigma = 7 dB the usual indoor shadowing (4-10 dB) plus scan-to-scan fading.
struct RssiModelParams {
  double p0_2g4_dbm = -40.0;
  double p0_5g_dbm = -46.7;
  double p0_6g_dbm = -48.0;
  double exponent = 3.0;
  double shadow_sd_db = 7.0;
  double outlier_weight = 0.05;
  double outlier_span_db = 100.0;

  Result<void> Validate() const;
  double PriorP0(BandFamily family) const;
};

// mu(d) = P0 - 10 n log10(max(d, 1 m)).
double RssiMeanDbm(double p0_dbm, double exponent, double distance_m);

class RssiModel {
 public:
  explicit RssiModel(const RssiModelParams& params) : params_(params) {}
  // p(L | d) in 1/dB, outlier floor included; `p0_sd_db` widens the Gaussian part.
  double Density(double level_dbm, double distance_m, double p0_dbm, double p0_sd_db = 0.0) const;
  // The same given the mean level mu(d) instead of the distance (p0_sd_db = 0).
  double DensityAroundMean(double level_dbm, double mean_dbm) const;
  // The likelihood of `level_dbm` tabulated at distances k * step_m (out.size() of them).
  void Tabulate(double level_dbm, double p0_dbm, double p0_sd_db, double step_m,
                std::span<float> out) const;
  const RssiModelParams& params() const { return params_; }

 private:
  RssiModelParams params_;
};

// The rate vector of one level: p(L | d_k) on [0, max_distance_m] like BuildRateVector, scaled so
// its maximum is 1 and raised to `exponent` (the same evidence tempering as ranges).
RateVector BuildRssiRateVector(const RssiModel& model, double level_dbm, double p0_dbm,
                               double p0_sd_db, const Eigen::Vector3d& ap_position_m,
                               double max_distance_m, double step_m, double exponent);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_RSSI_MODEL_H_
