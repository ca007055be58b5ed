// Supervised calibration from recordings with truth (known points or a surveyed walk): offsets per
// (OUI, sub-band, mode) and the two-sided observation model's parameters, fitted by maximum
// likelihood under the observation model. Fitting the model's offset rather than taking a mean of
// (range - distance) keeps the heavy right tail of NLOS ranges (Horn 2022 sec. 7-8) from dragging
// the offset up.
#ifndef RTTLOC_CORE_CALIBRATION_H_
#define RTTLOC_CORE_CALIBRATION_H_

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
};

// One sample per successful result of `replay` at a time its truth lines cover.
std::vector<CalibrationSample> CollectCalibrationSamples(const Site& site, const Replay& replay,
                                                         double device_height_m, int group = 0);

struct OffsetFit {
  OffsetKey key;
  int group = 0;
  double offset_m = 0.0;
  // Where the log-likelihood is 1.92 below its maximum (a 95% interval if samples were
  // independent; position-dependent errors make real ones wider).
  double ci95_low_m = 0.0;
  double ci95_high_m = 0.0;
  size_t n = 0;
};

// Maximum-likelihood offset for every (group, key) present, under the model of the key's mode.
std::vector<OffsetFit> FitOffsets(const std::vector<CalibrationSample>& samples,
                                  const ObservationModel& one_sided,
                                  const ObservationModel& two_sided);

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
