// Supervised calibration from recordings with truth (known points or a surveyed walk): offsets per
// (OUI, sub-band, mode) and the two-sided observation model's parameters, fitted by maximum
// likelihood under the observation model. Fitting the model's offset rather than taking a mean of
// (range - distance) keeps the heavy right tail of NLOS ranges (Horn 2022 sec. 7-8) from dragging
// the offset up.
#ifndef RTTLOC_CORE_CALIBRATION_H_
#define RTTLOC_CORE_CALIBRATION_H_

#include <cstdint>
#include <map>
#include <tuple>
#include <vector>

#include "core/observation_model.h"
#include "core/offsets.h"
#include "core/replay.h"
#include "core/site.h"

namespace rttloc::core {

struct CalibrationSample {
  OffsetKey key;
  double measured_m = 0.0;  // raw reported range, offset included
  double distance_m = 0.0;  // true 3-D distance from the device to the AP
  int group = 0;            // which site a sample comes from: offsets are fitted per group
  int point = 0;            // which truth position (known point) of its replay it was taken at
  // Samples of one AP taken within one cell of kClusterCellM share most of their error (it is
  // position-dependent), so the intervals resample whole clusters.
  int64_t cluster = 0;
};

inline constexpr double kClusterCellM = 10.0;

// Numbers truth positions (to the centimetre, per level): one place is one known point, in every
// replay that goes there.
class KnownPointIndex {
 public:
  int Of(const Eigen::Vector3d& position_m, int level);

 private:
  std::map<std::tuple<long, long, long, int>, int> points_;
};

// The index in site.aps of the AP each BSSID belongs to.
std::map<MacAddress, size_t> ApIndexByBssid(const Site& site);
// A device at `truth`, in absolute 3-D: at the truth's height, or `device_height_m` above the floor
// where the truth gives none.
Eigen::Vector3d DeviceAtTruth(const Site& site, const TruthEvent& truth, double device_height_m);

// One sample per successful result of `replay` at a time its truth lines cover; the device is at
// the truth's height, or `device_height_m` above the floor where the truth gives none. Samples
// taken at one truth position share a `point` number (the survey's known points), numbered by
// `points` so that several replays can share the numbering (by a fresh index when null).
std::vector<CalibrationSample> CollectCalibrationSamples(const Site& site, const Replay& replay,
                                                         double device_height_m, int group = 0,
                                                         KnownPointIndex* points = nullptr);

struct OffsetFit {
  OffsetKey key;
  int group = 0;
  double offset_m = 0.0;
  // 95% interval: the wider of the profile interval (where the log-likelihood is 1.92 below its
  // maximum, right if samples were independent) and the percentile interval of a bootstrap that
  // resamples clusters (samples of one AP near one place), which position-dependent errors need.
  double ci95_low_m = 0.0;
  double ci95_high_m = 0.0;
  size_t n = 0;
  size_t clusters = 0;
};

// Maximum-likelihood offset for every (group, key) present, under the model of the key's mode,
// with its interval (`bootstrap_draws` 0: the profile interval alone).
inline constexpr int kOffsetBootstrapDraws = 200;
std::vector<OffsetFit> FitOffsets(const std::vector<CalibrationSample>& samples,
                                  const ObservationModel& one_sided,
                                  const ObservationModel& two_sided,
                                  int bootstrap_draws = kOffsetBootstrapDraws, uint64_t seed = 1);

// How many known points a survey needs before the offset of a (group, key) stays within
// `tolerance_m` of the fit from all its points: over `orderings` random orders of the points, the
// offset is refitted from the first k points (k on a roughly geometric schedule) and `needed` is
// the first k after which every refit stays within the tolerance; the median over orders is
// reported. Without the true offsets this measures convergence, not bias.
struct PointsNeeded {
  OffsetKey key;
  int group = 0;
  size_t points = 0;         // distinct points with samples of the key
  size_t median_needed = 0;  // 0 if the orders never settled within the tolerance
  size_t worst_needed = 0;   // 0 if some order never settled
};
std::vector<PointsNeeded> PointsToTolerance(const std::vector<CalibrationSample>& samples,
                                            const ObservationModel& one_sided,
                                            const ObservationModel& two_sided,
                                            double tolerance_m = 1.0, int orderings = 20,
                                            uint64_t seed = 1);

// The classic calibration a least-squares user does: the median of (range - distance) per
// (group, key), which makes the median residual zero (for one-sided ranges this still leaves the
// distance-dependent NLOS excess in). The interval is a distribution-free 95% interval for the
// median from order statistics.
std::vector<OffsetFit> MedianOffsets(const std::vector<CalibrationSample>& samples);

struct TwoSidedModelFit {
  TwoSidedModelParams params;
  std::vector<OffsetFit> offsets;  // the two-sided offsets fitted with it
  double mean_log_likelihood = 0.0;
  size_t samples = 0;
  int evaluations = 0;
};

// Joint maximum-likelihood fit of the two-sided shape (ratio_right, width_left/right, soft_m and
// the outlier weight; ratio_left and the outlier span stay as given) and the two-sided offsets,
// from three starts (the given parameters, a ratio-like and an additive-like shape), keeping the
// most likely. soft_m is kept at or below 20 m. Needs at least 200 two-sided samples.
Result<TwoSidedModelFit> FitTwoSidedModel(const std::vector<CalibrationSample>& samples,
                                          const TwoSidedModelParams& start);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_CALIBRATION_H_
