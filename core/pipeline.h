// The localisation pipeline of DESIGN.md sec. 1: scans feed the AP table; the selector picks
// targets; each ranging result has its offset (per OUI, sub-band and mode) subtracted and becomes a
// rate vector through the observation model of its mode; the grid predicts (random walk) to the
// result's time, multiplies the rate vectors in, and yields an estimate. Time is passed in; nothing
// reads a clock.
#ifndef RTTLOC_CORE_PIPELINE_H_
#define RTTLOC_CORE_PIPELINE_H_

#include <deque>
#include <memory>
#include <optional>
#include <unordered_map>
#include <vector>

#include "core/ap_table.h"
#include "core/crossing_loss.h"
#include "core/estimate.h"
#include "core/grid_map.h"
#include "core/grid_posterior.h"
#include "core/multilateration.h"
#include "core/observation_model.h"
#include "core/offset_state.h"
#include "core/offsets.h"
#include "core/radio.h"
#include "core/rssi_calibration.h"
#include "core/rssi_model.h"
#include "core/selector.h"
#include "core/self_calibration.h"
#include "core/site.h"
#include "core/transition.h"

namespace rttloc::core {

enum class EstimatePoint { kMean, kMode };

// How ranges become a position: the Bayesian grid (ours), or the per-epoch baselines a user would
// otherwise write: robust weighted least squares (Huber) or plain least squares on the
// offset-corrected ranges (core/multilateration.h). The baselines keep everything else (offsets,
// AP selection, timing) the same, so comparisons are side by side. `nearest` is the RSSI baseline:
// the position of the AP heard loudest in the scans of the last `RssiOptions::max_age_s`.
enum class PositionMethod { kGrid, kWls, kLs, kNearest };
std::string_view PositionMethodName(PositionMethod method);  // "grid", "wls", "ls", "nearest"
Result<PositionMethod> ParsePositionMethod(std::string_view name);

// Which APs' scan levels become RSSI observations (core/rssi_model.h) in the grid: none, those of
// APs that gave no FTM success in the last `answered_within_s`, or all. Without FTM, every AP's.
enum class RssiUse { kOff, kUnanswered, kAll };
std::string_view RssiUseName(RssiUse use);  // "off", "unanswered", "all"
Result<RssiUse> ParseRssiUse(std::string_view name);

// Whether to range: always, never (each scan is an epoch and positions come from RSSI alone), or
// when the radio can (RadioCapabilities: a NIC without an FTM initiator, or a recording without
// ranges, positions from RSSI alone) and the method can position from scan levels.
enum class FtmUse { kYes, kNo, kAuto };
std::string_view FtmUseName(FtmUse use);  // "yes", "no", "auto"
Result<FtmUse> ParseFtmUse(std::string_view name);

struct RssiOptions {
  RssiUse use = RssiUse::kUnanswered;
  double max_age_s = 5.0;           // a scan level heard longer ago than this is stale
  double answered_within_s = 10.0;  // an AP with an FTM success this recent is answering
  // Likelihood tempering of a level when positioning from scan levels alone (without FTM, or while
  // no range has been usable for `answered_within_s`; docs/models.md section 8): each scan's level
  // enters once, seconds apart, so none by default (measured: BENCHMARKS.md, "Issue 5: RSSI
  // ranging"). Beside ranges, levels are tempered as one-sided ranges are
  // (PipelineOptions::evidence_exponent), so that their weight against FTM follows from the models.
  double alone_evidence_exponent = 1.0;
  RssiModelParams model;
  CrossingLossParams crossing;
  RssiCalibrationOptions calibration;

  Result<void> Validate() const;
};

struct PipelineOptions {
  GridOptions grid;
  MotionOptions motion;
  SelectionOptions selection;
  OneSidedModelParams one_sided;
  TwoSidedModelParams two_sided;
  double rate_step_m = 0.1;  // spacing of the rate vectors' distances
  // Likelihood tempering for correlated errors (docs/models.md section 3): one-sided ranges, and
  // two-sided ranges, whose errors are mostly the part that repeats from epoch to epoch.
  double evidence_exponent = 0.3;
  double two_sided_evidence_exponent = 0.1;
  // A device that stands still (its adaptive walking speed at MotionOptions::min_speed_mps) hears
  // every range from one place repeat that place's excess, so its posterior narrows faster than
  // its error falls. Its radius is never smaller than that of a second posterior, from the moment
  // it stopped, whose one-sided ranges (and scan levels beside them) take this exponent instead of
  // evidence_exponent (docs/models.md section 3). Off at evidence_exponent or above.
  double still_evidence_exponent = 0.06;
  // The same for two-sided ranges, against two_sided_evidence_exponent: off by default (the
  // rtt-walks walkers, at 0.03-0.06 m/s, look still, and their radius is honest without it).
  double two_sided_still_evidence_exponent = 0.1;
  int burst_size = 2;
  EstimatePoint point = EstimatePoint::kMean;
  PositionMethod method = PositionMethod::kGrid;
  SelfCalibrationOptions self_calibration;
  FtmUse ftm = FtmUse::kAuto;
  RssiOptions rssi;

  Result<void> Validate() const;
};

struct Fix {
  double t_s = 0.0;  // the measurement's time
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  double z_m = 0.0;  // absolute
  int level = 0;
  double accuracy_m = 0.0;  // the 68% radius published
  // The filter's; its accuracy_m leaves out the floor of offsets learned at few places.
  Estimate estimate;
  std::vector<MacAddress> used;  // BSSIDs whose ranges or scan levels went into this fix
};

struct PipelineCounters {
  size_t results = 0;           // range results seen
  size_t used = 0;              // successes that became rate vectors
  size_t no_offset = 0;         // one-sided successes without a known offset (not usable yet)
  size_t not_in_site = 0;       // BSSIDs the site does not know
  size_t failures = 0;          // no_response or failed
  size_t posterior_resets = 0;  // epochs whose ranges contradicted everything
  size_t rssi_used = 0;         // scan levels (one per AP and band) that became rate vectors
  size_t rssi_stale = 0;        // scan entries not used: heard too long ago, or already used
};

class Pipeline {
 public:
  static Result<std::unique_ptr<Pipeline>> Create(const Site& site, const PipelineOptions& options);

  // Takes the scan's levels as RSSI observations for the next epoch; without FTM the scan is the
  // epoch, and its fix (if any) is returned.
  std::optional<Fix> OnScan(const ScanEvent& event);
  // Targets for a ranging request at `now_s`; may be empty (nothing heard yet).
  RangeRequest NextRequest(double now_s, const RadioCapabilities& capabilities);
  // Predicts to the event's time and updates with its successes. No fix when nothing was usable.
  std::optional<Fix> OnRange(const RangeEvent& event);

  const Site& site() const { return site_; }
  const GridMap& grid() const { return map_; }
  const GridPosterior& posterior() const { return posterior_; }
  const ApTable& aps() const { return aps_; }
  // Offsets in use: the site's and the learned ones (core/self_calibration.h).
  std::vector<LearnedOffset> Offsets() const { return calibrator_.Offsets(); }
  // Takes offsets learned by an earlier run (the daemon's state file).
  void RestoreOffsets(const std::vector<LearnedOffset>& offsets) { calibrator_.Restore(offsets); }
  // Forgets what the ranges and levels of one Wi-Fi device taught: learned offsets and the RSSI
  // model's learned P0s go back to the site's and the priors (the device changed under it).
  void ForgetLearned();
  // Restored offsets that their first ranges contradicted since the last call (to be logged).
  std::vector<StaleOffset> TakeStaleOffsets() { return calibrator_.TakeStaleOffsets(); }
  // Every change of a learned offset since the last call: first estimates (to be logged) and
  // refits (to be traced).
  std::vector<OffsetChange> TakeOffsetChanges() { return calibrator_.TakeChanges(); }
  // The RSSI model's learned P0s (core/rssi_calibration.h).
  std::vector<LearnedP0> RssiP0s() const { return rssi_calibrator_.Learned(); }
  // Takes P0s learned by an earlier run with the same Wi-Fi device.
  void RestoreRssiP0s(const std::vector<LearnedP0>& p0s) { rssi_calibrator_.Restore(p0s); }
  // What the state file keeps for one Wi-Fi device (core/offset_state.h), taken back: the offsets,
  // and the P0s of APs the site still has at the same place. Returns how many P0s that was.
  size_t RestoreLearned(const DeviceOffsets& stored);
  // What it has learned, as the state file keeps it for `device`.
  DeviceOffsets Learned(const std::string& device, uint64_t written_usec) const;
  const PipelineOptions& options() const { return options_; }
  // Whether it ranges (FtmUse): if not, each scan is an epoch, positioned from its levels.
  bool ftm_active() const { return ftm_active_; }
  // Whether the last epoch positioned from scan levels alone: without FTM, or while ranging when no
  // range has been usable for RssiOptions::answered_within_s (nothing answers, or no offset yet).
  bool levels_alone() const { return levels_alone_; }
  // Whether the radio can range now (a mode in its RadioCapabilities); FtmUse::kAuto follows it.
  void SetRadioCanRange(bool can_range);
  const std::optional<Fix>& last_fix() const { return last_fix_; }
  const PipelineCounters& counters() const { return counters_; }
  // Offset to subtract from a result now, if one is known (the site's, or a learned one; two-sided
  // ranges start from 0 m).
  std::optional<double> OffsetFor(const MacAddress& bssid, int freq_mhz, RangingMode mode) const;
  // The same with the offset's uncertainty.
  std::optional<SelfCalibrator::OffsetInUse> OffsetInUseFor(const MacAddress& bssid, int freq_mhz,
                                                            RangingMode mode) const;

 private:
  Pipeline(const Site& site, const PipelineOptions& options, GridMap map);
  double MaxDistanceTo(const Eigen::Vector3d& ap_m) const;
  Eigen::Vector3d ApPosition(const ApRecord& record) const;  // absolute
  // The grid's predict + update + estimate for one epoch's usable ranges.
  std::optional<Fix> GridFix(double t_s, double dt_s);
  // The walking speed for the next prediction (core/transition.h, adaptive speed).
  double WalkingSpeed(double t_s) const;
  // The power that turns a rate vector tempered by evidence_exponent into the still model's.
  double StillPower() const {
    return options_.still_evidence_exponent / options_.evidence_exponent;
  }
  double TwoSidedStillPower() const {
    return options_.two_sided_still_evidence_exponent / options_.two_sided_evidence_exponent;
  }
  // The least-squares baselines' fix for one epoch.
  std::optional<Fix> MultilaterationFixAt(double t_s);
  // The nearest-AP baseline's fix.
  std::optional<Fix> NearestFixAt(double t_s);
  // Pending scan levels into rate vectors (and the RSSI calibrator), then the method's fix.
  // `place_doubt_m`: the least SelfCalibrator::OffsetInUse::place_doubt_m of the ranges used.
  std::optional<Fix> FinishEpoch(double t_s, double dt_s, std::vector<MacAddress> used,
                                 double place_doubt_m);
  std::optional<PriorFix> LastPriorFix() const;

  Site site_;
  PipelineOptions options_;
  bool ftm_active_;
  GridMap map_;
  GridPosterior posterior_;
  // Levels alone: this scan's evidence from a uniform start (made when first needed).
  std::optional<GridPosterior> scan_alone_;
  // Standing still (the adaptive walk at its floor): the posterior under the still model, from the
  // walk's posterior when the device stopped; it bounds the radius (PipelineOptions).
  std::optional<GridPosterior> still_posterior_;
  Transition transition_;
  Estimator estimator_;
  OneSidedModel one_sided_;
  TwoSidedRatioModel two_sided_;
  SelfCalibrator calibrator_;
  RssiModel rssi_model_;
  CrossingLossMap crossing_loss_;
  RssiCalibrator rssi_calibrator_;
  ApTable aps_;
  std::optional<double> last_time_s_;
  std::optional<double> last_range_used_s_;  // the last epoch with a range in its evidence
  bool levels_alone_ = false;
  std::optional<Fix> last_fix_;
  PipelineCounters counters_;
  std::vector<RateVector> rates_;
  // Per rate vector, the power that turns its tempering into the still model's (1: the same).
  std::vector<double> still_powers_;
  std::vector<RangeObservation> observations_;
  std::vector<ObservedRange> observed_;
  // Scan levels waiting for the next epoch, one per (AP, band family), and the last-seen time of
  // each BSSID's level already taken.
  struct PendingLevel {
    RssiLevel level;
    double seen_s = 0.0;
    MacAddress bssid;  // one of the levels' BSSIDs
  };
  std::vector<PendingLevel> pending_levels_;
  std::unordered_map<MacAddress, double, MacHash> level_seen_s_;
  std::deque<std::pair<double, Eigen::Vector2d>> track_;  // recent (t, estimate) for the speed
  MultilaterationOptions multilateration_;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_PIPELINE_H_
