// The transition model (Horn 2022 sec. 6): between updates the device does a random walk at walking
// speed. Implemented as masked diffusion: per axis, a box spread within runs of free cells that no
// wall cuts, mixed with the identity to give exactly the variance wanted. It conserves mass, never
// moves mass into a blocked cell or across a wall, and costs O(1) per cell whatever the speed.
#ifndef RTTLOC_CORE_TRANSITION_H_
#define RTTLOC_CORE_TRANSITION_H_

#include <optional>
#include <vector>

#include "core/grid_posterior.h"
#include "core/result.h"

namespace rttloc::core {

struct MotionOptions {
  double speed_mps = 1.4;  // "comfortable walking speed" (Horn's FTMRTT pages)
  // How long a walker keeps its heading. The per-axis variance added in dt is
  // speed^2 * dt * max(dt, persistence): Horn's step of speed * dt when persistence <= dt, and a
  // diffusion matching a walker who keeps going for `persistence` otherwise.
  double heading_persistence_s = 3.0;
  // Probability per second of moving to an adjacent level (same x, y), split between up and down.
  double level_change_per_s = 0.005;
  // Probability per second of being anywhere (mixes in a uniform distribution over free cells), so
  // a filter that locked onto a wrong place can recover.
  double relocalize_per_s = 0.002;
  double max_dt_s = 60.0;  // longer gaps are treated as this long
  // Adapt the walk to how fast the estimate has really been moving: the speed used is
  // adaptive_margin x (distance the estimate moved over the last speed_window_s) / window, kept in
  // [min_speed_mps, speed_mps]. A device that is still gets a tight prior, a walker a wide one.
  bool adaptive_speed = true;
  double min_speed_mps = 0.3;
  double speed_window_s = 10.0;
  double adaptive_margin = 3.0;

  Result<void> Validate() const;
};

// Per-axis variance (m^2) that one prediction over dt adds at `speed_mps`.
double StepVariance(const MotionOptions& options, double dt_s, double speed_mps);
inline double StepVariance(const MotionOptions& options, double dt_s) {
  return StepVariance(options, dt_s, options.speed_mps);
}

class Transition {
 public:
  Transition(const GridMap& map, const MotionOptions& options);

  // Walks at `speed_mps` (default: the configured walking speed).
  void Predict(GridPosterior& posterior, double dt_s, std::optional<double> speed_mps = {});
  const MotionOptions& options() const { return options_; }

 private:
  // One masked box-mixture pass along x (rows) or y (columns) with radius r cells and weight
  // lambda.
  void SpreadRows(std::span<float> values, int radius, double weight);
  void SpreadColumns(std::span<float> values, int radius, double weight);
  // Spreads one run [begin, end) of `line` (stride 1) in place.
  void SpreadRun(float* line, int begin, int end, int radius, double weight);
  void MixLevels(std::span<float> values, double probability);
  void MixUniform(std::span<float> values, double probability);
  // Masked diffusion with per-axis variance `variance_cells` (cells^2).
  void Spread(std::span<float> values, double variance_cells);

  const GridMap* map_;
  MotionOptions options_;
  std::vector<double> prefix_;  // running sums of q_i = p_i / n_i
  std::vector<float> column_;   // one gathered column block
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_TRANSITION_H_
