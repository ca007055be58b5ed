// Learning the RSSI model's P0 (core/rssi_model.h) while running, like the offsets of
// core/self_calibration.h. The path-loss exponent n and the shadowing sd stay at their priors: with
// one position per epoch and levels whose shadowing belongs to the place, n and P0 trade off along
// a ridge (a level is explained by a louder AP further away as well as by a quieter one nearer), so
// only P0 is learned, and n fixed keeps it well-conditioned.
//
//  1. Per band family, one common P0 for all APs: the first `init_samples` levels heard are
//     collected. If half of them came while the filter had confident fixes (FTM), P0 is the
//     maximum-likelihood one given those fixes; otherwise (RSSI only, or FTM not settled) it is the
//     maximum of the marginal likelihood of each scan's levels L_1..L_m, heard together from one
//     place x anywhere on the free floor F (points about 4 m apart),
//       p(L_1..L_m | P0) = 1/|F| sum_{x in F} prod_i p(L_i | d_i(x), P0).
//     Taking a scan's levels jointly makes their geometry count: a walk that keeps to one part of
//     the floor hears its APs as a device there would, where levels taken one by one, each
//     anywhere, read that part's levels as the band's. Scans do not report what they cannot hear,
//     but the weakest level heard is no censoring threshold: APs fade out over several dB, and
//     censoring at the weakest level made the fit worse (BENCHMARKS.md). Until then the band's
//     levels are not used (the prior P0 can be 20 dB off). A P0 so found (or restored) goes on
//     learning from the same likelihood over the last scans (3000 levels) that come without a
//     confident fix, every `init_samples` levels, by at most `max_step_db`: the first levels'
//     place no longer decides, and the filter's own fixes never teach it.
//  2. Per (AP, band family), EM with the filter's estimate as the truth: levels that arrive
//     while the previous fix is confident (at most `max_fix_accuracy_m`) become (level, distance)
//     samples; every `refit_every` samples the AP's P0 moves towards the maximum a posteriori P0
//     of its recent samples (the model's outlier floor makes it robust; a Gaussian prior of sd
//     `ap_prior_sd_db` around the band's common P0 keeps a few samples from running away), by at
//     most `max_step_db`, and never further than 3 `ap_prior_sd_db` from the band's. The P0's sd
//     (which widens the likelihood) starts at `ap_prior_sd_db` and shrinks as the steps get small.
#ifndef RTTLOC_CORE_RSSI_CALIBRATION_H_
#define RTTLOC_CORE_RSSI_CALIBRATION_H_

#include <Eigen/Core>
#include <deque>
#include <map>
#include <optional>
#include <span>
#include <vector>

#include "core/band.h"
#include "core/crossing_loss.h"
#include "core/grid_map.h"
#include "core/rssi_model.h"
#include "core/self_calibration.h"
#include "core/site.h"

namespace rttloc::core {

struct RssiCalibrationOptions {
  bool enabled = true;        // off: the prior P0s, with `prior_sd_db` of doubt, from the start
  double prior_sd_db = 10.0;  // how uncertain an unlearned prior P0 is
  size_t init_samples = 100;  // levels of a band family before its common P0 is fitted
  double max_fix_accuracy_m = 5.0;
  double max_fix_age_s = 1.0;
  size_t refit_every = 20;
  size_t window = 600;
  double max_step_db = 1.0;
  double ap_prior_sd_db = 4.0;
  double min_sd_db = 0.5;

  Result<void> Validate() const;
};

// One level of one (AP, band family) at one epoch.
struct RssiLevel {
  int ap_index = 0;
  BandFamily family = BandFamily::k5g;
  double level_dbm = 0.0;
};

struct LearnedP0 {
  int ap_index = -1;  // -1: the band family's common P0
  BandFamily family = BandFamily::k5g;
  double p0_dbm = 0.0;
  double sd_db = 0.0;
  size_t n = 0;  // levels that informed it
};

class RssiCalibrator {
 public:
  // `model` must outlive the calibrator.
  RssiCalibrator(const Site& site, const GridMap& map, const RssiModel& model,
                 const RssiCalibrationOptions& options,
                 const CrossingLossMap* crossing_loss = nullptr);

  struct P0InUse {
    double p0_dbm = 0.0;
    double sd_db = 0.0;
  };
  // nullopt while the band family's common P0 is still being collected for.
  std::optional<P0InUse> P0(int ap_index, BandFamily family) const;
  void Observe(double t_s, const std::vector<RssiLevel>& levels,
               const std::optional<PriorFix>& prior);
  // The band families' common P0s, then the APs' own, in key order.
  std::vector<LearnedP0> Learned() const;
  // Takes P0s learned by an earlier run with the same device (the daemon's state file): a band
  // family's common P0 is used at once, without collecting levels first; an AP's own goes on
  // learning from there.
  void Restore(const std::vector<LearnedP0>& p0s);

 private:
  struct Sample {
    int ap_index;
    double level_dbm;
    double distance_m;  // from the prior fix; negative when unknown
    size_t scan;        // the Observe call it came with: one scan, one place
  };
  struct FloorScan {
    std::vector<double> nll;  // -log p(the scan's levels | P0) at the band's grid of P0s
    size_t levels = 0;
  };
  struct BandState {
    std::vector<Sample> samples;  // until initialised
    std::optional<double> p0_dbm;
    size_t n = 0;
    // Without confident fixes the common P0 goes on learning from the floor: the last scans'
    // -log likelihoods per P0 of a fixed grid, about kFloorWindowLevels levels, and their sum (so
    // a refit costs no pass over the window).
    std::deque<FloorScan> floor_scans;
    std::vector<double> floor_nll;  // empty: it learns from fixes, not from the floor
    double floor_low_dbm = 0.0;     // the grid's first P0
    size_t floor_levels = 0;
    size_t since_floor_refit = 0;
  };
  // -log p(levels | P0) at P0 = low_dbm + k step_db, k < count, up to a constant: the levels
  // heard together from one place anywhere on the free floor.
  std::vector<double> ScanNll(std::span<const Sample> levels, double low_dbm, double step_db,
                              size_t count);
  // 10 n log10 d to each floor point, and the walls and obstacles on the way.
  const std::vector<double>& FloorLossesFrom(int ap_index);
  double CrossingLossDb(int ap_index, const Eigen::Vector3d& device_m) const;
  void StartFloorLearning(BandState& band);
  void AddScanToFloor(BandState& band, std::span<const Sample> levels);
  void RefitFromFloor(BandState& band);
  struct ApState {
    LearnedP0 learned;
    std::deque<Sample> samples;
    size_t since_refit = 0;
  };
  void Initialise(BandFamily family, BandState& band);
  void Refit(ApState& state, double band_p0_dbm);

  const RssiModel* model_;
  const CrossingLossMap* crossing_loss_ = nullptr;     // null: no crossing losses
  std::vector<std::pair<double, int>> level_heights_;  // the device's z on each level, its id
  RssiCalibrationOptions options_;
  std::vector<Eigen::Vector3d> ap_positions_m_;  // absolute
  std::map<BandFamily, BandState> bands_;
  std::map<std::pair<int, BandFamily>, ApState> aps_;
  size_t scans_ = 0;
  std::vector<Eigen::Vector3d> floor_points_m_;  // the free floor, about 4 m apart
  std::map<int, std::vector<double>> floor_losses_db_;
  std::vector<double> log_density_;  // log p(L | mu) as a function of L - mu
  std::vector<double> scratch_;      // per floor point and P0
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_RSSI_CALIBRATION_H_
