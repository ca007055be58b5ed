// Binned statistics of offset-corrected ranges against true distance, to check simulated (or
// recorded) one-sided ranges against Horn 2022 eq. 2 (mean) and eq. 3 (sd), as in Figure 5.
#ifndef RTTLOC_CORE_SIM_RANGE_STATS_H_
#define RTTLOC_CORE_SIM_RANGE_STATS_H_

#include <vector>

#include "core/ranging.h"
#include "core/replay.h"
#include "core/sim/range_model.h"
#include "core/site.h"

namespace rttloc::core {

struct RangeSample {
  double distance_m = 0.0;  // true 3-D distance
  double range_m = 0.0;     // reported range minus the offset
};

// Successful results of `mode` paired with the distance from the truth line at the same t. Results
// whose BSSID is not in the site, or whose (OUI, sub-band, mode) has no offset, are skipped.
std::vector<RangeSample> RangeSamplesFromReplay(const Site& site, const Replay& replay,
                                                RangingMode mode);

struct DistanceBin {
  double lo_m = 0.0, hi_m = 0.0;
  int count = 0;
  double mean_distance_m = 0.0;
  double mean_ratio = 0.0;  // mean of y / x
  double eq2_ratio = 0.0;   // mean of mu(x) / x over the bin's samples
  double sd_m = 0.0;        // sd of y - mu(x)
  double eq3_sd_m = 0.0;    // rms of sigma(x) over the bin's samples
  double below_one = 0.0;   // fraction of y / x < 1
};

// Bins samples by distance at `edges_m` (ascending); bins with fewer than 2 samples are dropped.
std::vector<DistanceBin> BinByDistance(const std::vector<RangeSample>& samples,
                                       const std::vector<double>& edges_m,
                                       const OneSidedRangeParams& params = {});

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_RANGE_STATS_H_
