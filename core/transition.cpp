#include "core/transition.h"

#include <algorithm>
#include <cmath>

namespace rttloc::core {
namespace {

constexpr int kColumnBlock = 16;  // columns gathered together: one cache line of floats per row

// Variance (cells^2) of a discrete uniform spread over [-r, r].
double BoxVariance(int radius) { return radius * (radius + 1) / 3.0; }

}  // namespace

Result<void> MotionOptions::Validate() const {
  if (!(speed_mps >= 0.0 && speed_mps <= 50.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "speed must be 0..50 m/s");
  }
  if (!(heading_persistence_s >= 0.0 && heading_persistence_s <= 60.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "heading persistence must be 0..60 s");
  }
  if (!(level_change_per_s >= 0.0 && level_change_per_s <= 1.0) ||
      !(relocalize_per_s >= 0.0 && relocalize_per_s <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "per-second probabilities must be 0..1");
  }
  if (!(max_dt_s > 0.0)) return MakeError(ErrorCode::kInvalidArgument, "max dt must be positive");
  if (!(min_speed_mps >= 0.0 && min_speed_mps <= speed_mps) || !(speed_window_s > 0.0) ||
      !(adaptive_margin >= 1.0)) {
    return MakeError(
        ErrorCode::kInvalidArgument,
        "adaptive speed wants 0 <= min speed <= speed, a positive window, margin >= 1");
  }
  return Ok();
}

double StepVariance(const MotionOptions& options, double dt_s, double speed_mps) {
  dt_s = std::clamp(dt_s, 0.0, options.max_dt_s);
  return speed_mps * speed_mps * dt_s * std::max(dt_s, options.heading_persistence_s);
}

Transition::Transition(const GridMap& map, const MotionOptions& options)
    : map_(&map), options_(options) {}

void Transition::Predict(GridPosterior& posterior, double dt_s, std::optional<double> speed_mps) {
  const double speed = speed_mps.value_or(options_.speed_mps);
  if (!(dt_s > 0.0)) return;
  dt_s = std::min(dt_s, options_.max_dt_s);
  std::span<float> values = posterior.mutable_values();
  const double cell2 = map_->cell_m() * map_->cell_m();
  Spread(values, StepVariance(options_, dt_s, speed) / cell2);
  if (map_->level_count() > 1 && options_.level_change_per_s > 0.0) {
    MixLevels(values, 1.0 - std::exp(-options_.level_change_per_s * dt_s));
  }
  if (options_.relocalize_per_s > 0.0) {
    MixUniform(values, 1.0 - std::exp(-options_.relocalize_per_s * dt_s));
  }
}

void Transition::Spread(std::span<float> values, double variance_cells) {
  if (!(variance_cells > 0.0)) return;
  // The smallest box whose variance reaches the target, mixed with "stay" to hit it exactly.
  int radius = 1;
  while (BoxVariance(radius) < variance_cells) ++radius;
  radius = std::min(radius, std::max(map_->nx(), map_->ny()));
  const double weight = std::min(1.0, variance_cells / BoxVariance(radius));
  SpreadRows(values, radius, weight);
  SpreadColumns(values, radius, weight);
}

void Transition::SpreadRun(float* line, int begin, int end, int radius, double weight) {
  const int length = end - begin;
  if (length <= 1) return;
  prefix_.resize(static_cast<size_t>(length) + 1);
  prefix_[0] = 0.0;
  for (int i = begin; i < end; ++i) {
    // Source i spreads its mass evenly over the n_i cells of its window that lie in the run.
    const int n = std::min(i + radius, end - 1) - std::max(i - radius, begin) + 1;
    prefix_[i - begin + 1] = prefix_[i - begin] + static_cast<double>(line[i]) / n;
  }
  for (int j = begin; j < end; ++j) {
    const double spread = prefix_[std::min(j + radius, end - 1) - begin + 1] -
                          prefix_[std::max(j - radius, begin) - begin];
    const double mixed = (1.0 - weight) * line[j] + weight * std::max(0.0, spread);
    line[j] = static_cast<float>(mixed);
  }
}

void Transition::SpreadRows(std::span<float> values, int radius, double weight) {
  const int nx = map_->nx();
  for (int level = 0; level < map_->level_count(); ++level) {
    for (int iy = 0; iy < map_->ny(); ++iy) {
      const size_t row = map_->Index(level, iy, 0);
      int ix = 0;
      while (ix < nx) {
        if (!map_->IsFree(row + ix)) {
          ++ix;
          continue;
        }
        const int begin = ix;
        while (ix + 1 < nx && map_->IsFree(row + ix + 1) && !map_->EastClosed(row + ix)) ++ix;
        ++ix;
        SpreadRun(values.data() + row, begin, ix, radius, weight);
      }
    }
  }
}

void Transition::SpreadColumns(std::span<float> values, int radius, double weight) {
  const int nx = map_->nx(), ny = map_->ny();
  column_.resize(static_cast<size_t>(kColumnBlock) * ny);
  for (int level = 0; level < map_->level_count(); ++level) {
    for (int first = 0; first < nx; first += kColumnBlock) {
      const int width = std::min(kColumnBlock, nx - first);
      for (int iy = 0; iy < ny; ++iy) {
        const float* source = values.data() + map_->Index(level, iy, first);
        for (int b = 0; b < width; ++b) column_[static_cast<size_t>(b) * ny + iy] = source[b];
      }
      for (int b = 0; b < width; ++b) {
        float* line = column_.data() + static_cast<size_t>(b) * ny;
        int iy = 0;
        while (iy < ny) {
          const size_t cell = map_->Index(level, iy, first + b);
          if (!map_->IsFree(cell)) {
            ++iy;
            continue;
          }
          const int begin = iy;
          while (iy + 1 < ny && map_->IsFree(map_->Index(level, iy + 1, first + b)) &&
                 !map_->NorthClosed(map_->Index(level, iy, first + b))) {
            ++iy;
          }
          ++iy;
          SpreadRun(line, begin, iy, radius, weight);
        }
      }
      for (int iy = 0; iy < ny; ++iy) {
        float* target = values.data() + map_->Index(level, iy, first);
        for (int b = 0; b < width; ++b) target[b] = column_[static_cast<size_t>(b) * ny + iy];
      }
    }
  }
}

void Transition::MixLevels(std::span<float> values, double probability) {
  const size_t per_level = map_->cells_per_level();
  const int levels = map_->level_count();
  column_.assign(values.begin(), values.end());  // reuse as a copy of the prior
  for (size_t cell = 0; cell < per_level; ++cell) {
    for (int level = 0; level < levels; ++level) {
      const size_t index = level * per_level + cell;
      if (!map_->IsFree(index)) continue;
      // Half the moving mass goes up, half down, and only into free cells; what cannot move stays.
      double moved_out = 0.0;
      for (int neighbour : {level - 1, level + 1}) {
        if (neighbour < 0 || neighbour >= levels) continue;
        const size_t target = neighbour * per_level + cell;
        if (!map_->IsFree(target)) continue;
        const double amount = 0.5 * probability * column_[index];
        values[target] += static_cast<float>(amount);
        moved_out += amount;
      }
      values[index] -= static_cast<float>(moved_out);
    }
  }
}

void Transition::MixUniform(std::span<float> values, double probability) {
  double total = 0.0;
  for (float value : values) total += value;
  const float share = static_cast<float>(probability * total / map_->free_count());
  const float keep = static_cast<float>(1.0 - probability);
  const auto& free = map_->free_mask();
  for (size_t i = 0; i < values.size(); ++i) {
    if (free[i]) values[i] = keep * values[i] + share;
  }
}

}  // namespace rttloc::core
