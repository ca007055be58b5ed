// Dense simulated recordings (DESIGN.md sec. 4): a walk through a scenario with a scan every
// 2.5-3.5 s and, every 0.25 s, a range event holding a result for every BSSID of every AP radio
// that answered (DFS radios are left out: the initiator cannot range there), plus the walker's
// true position. A replay backend can then answer any subset of targets.
#ifndef RTTLOC_CORE_SIM_DENSE_REPLAY_H_
#define RTTLOC_CORE_SIM_DENSE_REPLAY_H_

#include <Eigen/Core>
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "core/ranging.h"
#include "core/result.h"
#include "core/sim/sim_world.h"

namespace rttloc::core {

// Where a survey holds the device still: at a known floor point, or at an AP (the AP-to-AP
// calibration of the paper's future work: the initiator at AP i ranges to the others).
struct SurveyStop {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  double height_m = 1.2;  // above the floor
  double dwell_s = 10.0;
  int at_ap = -1;  // the AP the device stands at (not ranged), or -1
};

struct DenseReplayOptions {
  uint64_t seed = 1;  // with `walk`: the route and every per-measurement draw
  int walk = 1;       // 1, 2, ...: each a different walk through the same world
  double seconds = 300.0;
  RangingMode mode = RangingMode::kOneSided;
  int burst_size = 2;
  double range_period_s = 0.25;
  std::string site_file;  // what the header's "site" names
  // A survey instead of a walk: the device stands at each stop in turn, and `seconds` is ignored.
  std::vector<SurveyStop> stops;
};

// `count` known points of the scenario's site, chosen at random by `seed` without repetition
// (all of them if it has fewer), each held for `dwell_s`.
std::vector<SurveyStop> KnownPointStops(const Scenario& scenario, int count, uint64_t seed,
                                        double dwell_s);
// One stop at every AP, at its height.
std::vector<SurveyStop> ApStops(const Scenario& scenario, double dwell_s);

struct DenseReplayStats {
  int scans = 0;
  int ranges = 0;
  long results = 0;
};

// Writes the replay to `out`. The world fixes the environment; the options pick the walk.
Result<DenseReplayStats> WriteDenseReplay(const SimWorld& world, const DenseReplayOptions& options,
                                          std::ostream& out);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_DENSE_REPLAY_H_
