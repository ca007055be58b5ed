#include "core/rate_vector.h"

#include <algorithm>
#include <cmath>

namespace rttloc::core {

float RateVector::At(double distance_m) const {
  const double u = distance_m / step_m;
  const size_t last = values.size() - 1;
  if (!(u < static_cast<double>(last))) return values[last];
  const size_t k = static_cast<size_t>(u);
  const float fraction = static_cast<float>(u - static_cast<double>(k));
  return values[k] + fraction * (values[k + 1] - values[k]);
}

RateVector BuildRateVector(const ObservationModel& model, double y_m,
                           const Eigen::Vector3d& ap_position_m, double max_distance_m,
                           double step_m, double exponent, double offset_sd_m) {
  RateVector rate = SizedRateVector(ap_position_m, max_distance_m, step_m);
  const size_t count = rate.values.size();
  if (offset_sd_m > 0.0) {
    // Gauss-Hermite nodes and weights for the integral over a standard normal (weights sum to 1).
    static constexpr double kNodes[] = {
        -3.750439717725742, -2.366759410734541, -1.154405394739968, 0.0,
        1.154405394739968,  2.366759410734541,  3.750439717725742};
    static constexpr double kWeights[] = {0.000548268855972, 0.030757123967586, 0.240123178605013,
                                          0.457142857142857, 0.240123178605013, 0.030757123967586,
                                          0.000548268855972};
    std::fill(rate.values.begin(), rate.values.end(), 0.0f);
    std::vector<float> term(count);
    for (int j = 0; j < 7; ++j) {
      model.Tabulate(y_m + offset_sd_m * kNodes[j], step_m, term);
      for (size_t k = 0; k < count; ++k)
        rate.values[k] += static_cast<float>(kWeights[j]) * term[k];
    }
  } else {
    model.Tabulate(y_m, step_m, rate.values);
  }
  ScaleToPeak(rate, exponent);
  return rate;
}

RateVector SizedRateVector(const Eigen::Vector3d& ap_position_m, double max_distance_m,
                           double step_m) {
  RateVector rate;
  rate.ap_position_m = ap_position_m;
  rate.step_m = step_m;
  rate.values.resize(
      std::max<size_t>(2, static_cast<size_t>(std::ceil(max_distance_m / step_m)) + 2));
  return rate;
}

void ScaleToPeak(RateVector& rate, double exponent) {
  const float peak = *std::max_element(rate.values.begin(), rate.values.end());
  if (!(peak > 0.0f && std::isfinite(peak))) {
    std::fill(rate.values.begin(), rate.values.end(), 1.0f);  // no information
    return;
  }
  const float scale = 1.0f / peak;
  if (exponent == 1.0) {
    for (float& value : rate.values) value *= scale;
  } else {
    for (float& value : rate.values) value = std::pow(value * scale, static_cast<float>(exponent));
  }
}

}  // namespace rttloc::core
