#include "core/grid_posterior.h"

#include "core/crossing_loss.h"

#include <algorithm>
#include <cmath>

#if defined(__x86_64__)
#include <immintrin.h>
#define RTTLOC_HAVE_X86 1
#endif

namespace rttloc::core {
namespace {

// Products of many small rate values would otherwise produce denormals, which are two orders of
// magnitude slower on x86; they carry no information worth keeping, so flush them to zero.
class ScopedFlushDenormals {
 public:
#ifdef RTTLOC_HAVE_X86
  ScopedFlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040); }  // FTZ | DAZ
  ~ScopedFlushDenormals() { _mm_setcsr(saved_); }

 private:
  unsigned int saved_;
#endif
};

// r at fractional table index u, linearly interpolated; u below last_f keeps k + 1 in the table.
inline float RateAt(const float* __restrict table, float u, float last_f) {
  u = u < last_f ? u : last_f;
  const int k = static_cast<int>(u);
  const float fraction = u - static_cast<float>(k);
  const float a = table[k];
  const float b = table[k + 1];
  return a + fraction * (b - a);
}

// row[i] *= r(sqrt(dx2[i] + c)), r interpolated from `table` (last index `last`). Written so that
// the compiler vectorises it; the two table reads stay scalar loads, which measured faster here
// than AVX2 or AVX-512 gathers. target_clones adds an AVX2 copy chosen at load time where the CPU
// has it.
#if defined(RTTLOC_HAVE_X86) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("avx2", "default")))
#endif
void MultiplyRow(float* __restrict row, const float* __restrict dx2_m2, int count, float c_m2,
                 const float* __restrict table, int last, float inverse_step) {
  const float last_f = static_cast<float>(last) - 0.001f;
  for (int i = 0; i < count; ++i) {
    row[i] *= RateAt(table, __builtin_sqrtf(dx2_m2[i] + c_m2) * inverse_step, last_f);
  }
}

// The same with each cell's distance first multiplied by the factor of its code.
void MultiplyRowScaled(float* __restrict row, const float* __restrict dx2_m2,
                       const uint8_t* __restrict codes, const float* __restrict factors, int count,
                       float c_m2, const float* __restrict table, int last, float inverse_step) {
  const float last_f = static_cast<float>(last) - 0.001f;
  for (int i = 0; i < count; ++i) {
    row[i] *=
        RateAt(table, __builtin_sqrtf(dx2_m2[i] + c_m2) * factors[codes[i]] * inverse_step, last_f);
  }
}

}  // namespace

GridPosterior::GridPosterior(const GridMap& map) : map_(&map), values_(map.cell_count()) {
  ResetUniform();
}

void GridPosterior::ResetUniform() {
  const float uniform = 1.0f / static_cast<float>(map_->free_count());
  const auto& free = map_->free_mask();
  for (size_t i = 0; i < values_.size(); ++i) values_[i] = free[i] ? uniform : 0.0f;
}

double GridPosterior::Normalize() {
  double total = 0.0;
  for (float value : values_) total += value;
  if (!(total > 0.0) || !std::isfinite(total)) {
    ResetUniform();
    return total;
  }
  const float scale = static_cast<float>(1.0 / total);
  for (float& value : values_) value *= scale;
  return total;
}

GridPosterior::UpdateStats GridPosterior::Update(std::span<const RateVector> rates) {
  UpdateStats stats;
  stats.rate_vectors = rates.size();
  if (rates.empty()) return stats;
  ScopedFlushDenormals flush;
  const int nx = map_->nx();
  dx2_m2_.resize(rates.size() * static_cast<size_t>(nx));
  for (size_t r = 0; r < rates.size(); ++r) {
    for (int ix = 0; ix < nx; ++ix) {
      const double dx = map_->CellX(ix) - rates[r].ap_position_m.x();
      dx2_m2_[r * nx + ix] = static_cast<float>(dx * dx);
    }
  }
  for (int level = 0; level < map_->level_count(); ++level) {
    const double device_z = map_->DeviceZ(level);
    for (int iy = 0; iy < map_->ny(); ++iy) {
      float* row = values_.data() + map_->Index(level, iy, 0);
      const double y = map_->CellY(iy);
      for (size_t r = 0; r < rates.size(); ++r) {
        const RateVector& rate = rates[r];
        const double dy = y - rate.ap_position_m.y();
        const double dz = device_z - rate.ap_position_m.z();
        if (rate.cell_scale != nullptr && rate.cell_scale->level_index == level) {
          MultiplyRowScaled(row, dx2_m2_.data() + r * nx,
                            rate.cell_scale->codes.data() + static_cast<size_t>(iy) * nx,
                            rate.cell_scale->factors, nx, static_cast<float>(dy * dy + dz * dz),
                            rate.values.data(), static_cast<int>(rate.values.size()) - 1,
                            static_cast<float>(1.0 / rate.step_m));
          continue;
        }
        MultiplyRow(row, dx2_m2_.data() + r * nx, nx, static_cast<float>(dy * dy + dz * dz),
                    rate.values.data(), static_cast<int>(rate.values.size()) - 1,
                    static_cast<float>(1.0 / rate.step_m));
      }
    }
  }
  const double total = Normalize();
  stats.reset = !(total > 0.0) || !std::isfinite(total);
  return stats;
}

}  // namespace rttloc::core
