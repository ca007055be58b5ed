// A spatially smooth random field with a standard normal marginal, built from random Fourier
// features (Rahimi & Recht 2007): z(p) = sqrt(2/K) sum_k cos(w_k . p + phi_k), w_k ~ N(0, I/l^2),
// phi_k ~ U(0, 2 pi), whose covariance approaches exp(-|p - q|^2 / (2 l^2)). The simulator uses
// it for everything that depends on where the device is rather than on when it measures:
// the NLOS excess of each (AP, band) and the shadowing of its signal.
#ifndef RTTLOC_CORE_SIM_RANDOM_FIELD_H_
#define RTTLOC_CORE_SIM_RANDOM_FIELD_H_

#include <Eigen/Core>
#include <vector>

#include "core/sim/rng.h"

namespace rttloc::core {

class SmoothField {
 public:
  SmoothField() = default;
  SmoothField(Rng& rng, double correlation_length_m, int features = 48);

  double At(const Eigen::Vector2d& point_m) const;
  double correlation_length_m() const { return correlation_length_m_; }

 private:
  std::vector<Eigen::Vector2d> frequencies_per_m_;
  std::vector<double> phases_;
  double scale_ = 0.0;
  double correlation_length_m_ = 0.0;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_RANDOM_FIELD_H_
