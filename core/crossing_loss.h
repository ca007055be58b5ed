// Wall and obstacle losses for scan levels: the multi-wall extension of the log-distance model
// (Motley and Keenan 1988; COST 231 final report sec. 4.7),
//
//   L = P0 - 10 n log10(d) - min(sum_k N_k L_k, L_max) + s,
//
// N_k the walls, or the edges of obstacles of kind k, that the straight path from the AP to the
// device crosses on the AP's level (a path through a shelf crosses two of its edges), L_k the loss
// of one. The loss is folded into the distance, d_eff = d 10^(loss / (10 n)), so that one rate
// vector over distance per level still serves every cell (core/grid_posterior.h).
#ifndef RTTLOC_CORE_CROSSING_LOSS_H_
#define RTTLOC_CORE_CROSSING_LOSS_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/band.h"
#include "core/grid_map.h"
#include "core/obstacle_index.h"
#include "core/replay.h"
#include "core/result.h"
#include "core/site.h"

namespace rttloc::core {

// The largest loss and cap the configuration takes (dB): a cap this high is none.
inline constexpr double kNoCapDb = 60.0;

struct CrossingLossParams {
  double wall_db = 0.0;                            // per wall crossed
  std::map<std::string, double> obstacle_edge_db;  // per edge of an obstacle of that kind crossed
  double max_db = kNoCapDb;                        // the sum is capped here

  bool Any() const;  // some loss is positive
  Result<void> Validate() const;
};

// One AP's loss to every cell of its level, in quarter decibels, and the distance factor of each
// code: what GridPosterior::Update multiplies a cell's distance by.
struct CellScale {
  int level_index = 0;
  std::vector<uint8_t> codes;      // one per cell of the level, GridMap order
  const float* factors = nullptr;  // 256 entries
  double max_factor = 1.0;         // the largest of its cells': rate vectors must reach this far
};

class CrossingLossMap {
 public:
  // `exponent` is the path-loss exponent n the losses are folded into the distance with.
  CrossingLossMap(const Site& site, const GridMap& map, const CrossingLossParams& params,
                  double exponent);

  bool enabled() const { return enabled_; }
  // Loss (dB) from AP `ap_index` to a device at `xy` on level `level_id`: none from another level.
  double LossDb(int ap_index, const Eigen::Vector2d& xy, int level_id) const;
  // Every cell's loss from AP `ap_index`, computed on first use and kept.
  const CellScale& CellsOf(int ap_index) const;

 private:
  double Sum(const ObstacleIndex& index, const Eigen::Vector2d& from,
             const Eigen::Vector2d& to) const;

  const Site* site_ = nullptr;
  const GridMap* map_ = nullptr;
  CrossingLossParams params_;
  bool enabled_ = false;
  std::map<int, ObstacleIndex> indexes_;  // per level id
  std::array<float, 256> factors_{};
  mutable std::map<int, std::unique_ptr<CellScale>> cells_;
};

// Supervised fit (rttloc calibrate --rssi): scan levels heard at known positions, each AP radio's
// level averaged over its BSSIDs per scan as the pipeline does.
struct LevelSample {
  int ap_index = 0;
  BandFamily family = BandFamily::k5g;
  double level_dbm = 0.0;
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  int level = 0;
  double distance_m = 0.0;  // 3-D, device to AP
};

std::vector<LevelSample> CollectLevelSamples(const Site& site, const Replay& replay,
                                             double device_height_m);

struct LossInterval {
  double low = 0.0, high = 0.0;
};

struct CrossingLossFit {
  double exponent = 0.0;
  CrossingLossParams losses;
  double residual_sd_db = 0.0;  // robust (MAD) sd of what the fit leaves
  size_t levels = 0;
  size_t radios = 0;  // (AP, band family) pairs, each with a level at 1 m of its own
  // How often each loss was crossed in the samples, for the report: a kind never crossed is
  // not fitted (its loss stays 0).
  size_t wall_crossings = 0;
  std::map<std::string, size_t> obstacle_edge_crossings;
  // 95% percentile intervals of a bootstrap over clusters (one AP, one kLevelClusterCellM cell):
  // the levels of one AP heard near one place share their shadowing, so they are not resampled one
  // by one. Empty without draws or with fewer than kLossBootstrapMinClusters clusters; a kind has
  // none if fewer than half the draws crossed it.
  size_t clusters = 0;
  std::optional<LossInterval> exponent_ci95;
  std::optional<LossInterval> wall_db_ci95;
  std::map<std::string, LossInterval> obstacle_edge_db_ci95;
};

inline constexpr int kLossBootstrapDraws = 200;
// Twice the ranges' kClusterCellM: with 10 m cells the intervals held the simulated store's true
// losses less often (BENCHMARKS.md, "Intervals on the fitted losses").
inline constexpr double kLevelClusterCellM = 20.0;
inline constexpr size_t kLossBootstrapMinClusters = 10;

// Robust (Huber) least squares of the levels on their paths: each radio's level at 1 m, the
// exponent n and every loss crossed, losses held at 0 or above. The fit has no cap (max_db is
// kNoCapDb): with one, the least squares have optima where a loss is large and the paths it
// crosses are all capped, and the robust spread hardly tells them from the right one; nor do
// held-out levels choose the cap reliably (BENCHMARKS.md, "Walls and obstacles in the RSSI
// model"). `bootstrap_draws` 0: no intervals.
Result<CrossingLossFit> FitCrossingLosses(const Site& site, std::span<const LevelSample> samples,
                                          int bootstrap_draws = kLossBootstrapDraws,
                                          uint64_t seed = 1);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_CROSSING_LOSS_H_
