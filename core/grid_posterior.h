// The Bayesian grid update of Horn 2022 sec. 6: the posterior over the grid's cells is multiplied,
// cell by cell, by each responding AP's rate vector interpolated at the cell's 3-D distance to the
// AP, then renormalised. Blocked cells hold no mass.
#ifndef RTTLOC_CORE_GRID_POSTERIOR_H_
#define RTTLOC_CORE_GRID_POSTERIOR_H_

#include <span>
#include <vector>

#include "core/grid_map.h"
#include "core/rate_vector.h"

namespace rttloc::core {

class GridPosterior {
 public:
  // Starts uniform over the free cells.
  explicit GridPosterior(const GridMap& map);

  const GridMap& map() const { return *map_; }
  std::span<const float> values() const { return values_; }
  // For the transition; callers keep blocked cells at 0.
  std::span<float> mutable_values() { return values_; }

  void ResetUniform();

  struct UpdateStats {
    size_t rate_vectors = 0;
    bool reset = false;  // every cell underflowed (contradicting ranges): restarted uniform
  };
  // Multiplies in every rate vector, then renormalises to a total of 1.
  UpdateStats Update(std::span<const RateVector> rates);

  // Scales to a total of 1 over all cells; returns the total before. A zero or non-finite total
  // resets to uniform.
  double Normalize();

 private:
  const GridMap* map_;
  std::vector<float> values_;
  std::vector<float> dx2_m2_;
  std::vector<std::vector<float>>
      pairs_;  // per rate vector, squared x distance from each column to the AP
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_GRID_POSTERIOR_H_
