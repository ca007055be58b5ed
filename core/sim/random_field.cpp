#include "core/sim/random_field.h"

#include <cmath>
#include <numbers>

namespace rttloc::core {

SmoothField::SmoothField(Rng& rng, double correlation_length_m, int features)
    : correlation_length_m_(correlation_length_m) {
  frequencies_per_m_.reserve(features);
  phases_.reserve(features);
  for (int k = 0; k < features; ++k) {
    const double wx = rng.Normal() / correlation_length_m;
    const double wy = rng.Normal() / correlation_length_m;
    frequencies_per_m_.emplace_back(wx, wy);
    phases_.push_back(rng.Uniform(0.0, 2.0 * std::numbers::pi));
  }
  scale_ = features > 0 ? std::sqrt(2.0 / features) : 0.0;
}

double SmoothField::At(const Eigen::Vector2d& point_m) const {
  double sum = 0.0;
  for (size_t k = 0; k < phases_.size(); ++k) {
    sum += std::cos(frequencies_per_m_[k].dot(point_m) + phases_[k]);
  }
  return scale_ * sum;
}

}  // namespace rttloc::core
