// The simulated radio environment of a scenario: what a device at some point of the floor would
// measure. Slow, position-dependent effects (path loss, shadowing, wall and shelf crossings, the
// NLOS range excess) are fixed by the world's seed; fast ones (fading, burst noise, which attempts
// succeed) come from the caller's random stream, so recordings and the closed-loop radio share
// the same environment. Range statistics: range_model.h.
#ifndef RTTLOC_CORE_SIM_SIM_WORLD_H_
#define RTTLOC_CORE_SIM_SIM_WORLD_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "core/mac.h"
#include "core/obstacle_index.h"
#include "core/offsets.h"
#include "core/ranging.h"
#include "core/sim/random_field.h"
#include "core/sim/range_model.h"
#include "core/sim/rng.h"
#include "core/sim/scenario.h"

namespace rttloc::core {

struct BssidRef {
  int ap = 0;
  int radio = 0;  // index into ScenarioAp::radios
  int slot = 0;   // index into ApRadio::bssids
};

// One AP radio as seen from one point.
struct LinkState {
  double distance_m = 0.0;  // true 3-D distance
  double rssi_dbm = 0.0;    // mean level: path loss, crossings and shadowing
  double excess_z = 0.0;    // the NLOS excess field here (standard normal)
  double one_sided_crossing_excess_m = 0.0;
  double two_sided_crossing_excess_m = 0.0;
  int obstacle_edges = 0;  // obstacle edges the straight path crosses
  int wall_crossings = 0;
};

// One burst to one AP radio; the radio's BSSIDs share it (same radio, same channel).
struct BurstOutcome {
  int attempts = 0;
  int successes = 0;
  double range_m = 0.0;  // mean of the successful attempts, offset not included
  double sd_m = 0.0;     // their sample sd (0 for a single success)
  double rssi_dbm = 0.0;
};

class SimWorld {
 public:
  SimWorld(Scenario scenario, uint64_t seed);

  const Scenario& scenario() const { return scenario_; }
  const ObstacleIndex& obstacles() const { return obstacles_; }

  Eigen::Vector3d DevicePosition(const Eigen::Vector2d& xy) const;
  LinkState Link(int ap, int radio, const Eigen::Vector2d& xy) const;
  // The same from anywhere (absolute height), e.g. an initiator placed at another AP. Crossings
  // are still counted in the plan: obstacles are taken to reach any height.
  LinkState LinkFrom(int ap, int radio, const Eigen::Vector3d& device) const;

  double AttemptSuccessProbability(double rssi_dbm) const;
  double ScanDetectProbability(double rssi_dbm) const;

  BurstOutcome Burst(const LinkState& link, RangingMode mode, int bw_mhz, int attempts,
                     Rng& rng) const;
  // The result one BSSID of the burst's radio reports; `bw_mhz` as ranged.
  RangeResult ResultFor(const BssidRef& ref, const BurstOutcome& burst, RangingMode mode,
                        int bw_mhz, Rng& rng) const;
  // One best-effort scan: each BSS heard with a probability that falls with its level.
  std::vector<ScanBss> Scan(const Eigen::Vector2d& xy, bool ftm_responders, Rng& rng) const;

  std::optional<BssidRef> FindBssid(const MacAddress& bssid) const;
  const MacAddress& Bssid(const BssidRef& ref) const;
  const ApRadio& RadioOf(const BssidRef& ref) const;
  // The true offset of an AP radio in a mode (what the site's offsets block says).
  double OffsetM(int ap, int radio, RangingMode mode) const;

 private:
  Scenario scenario_;
  ObstacleIndex obstacles_;
  std::vector<CrossingEffect> kind_effects_;      // by ObstacleIndex kind index
  std::vector<std::vector<SmoothField>> excess_;  // [ap][radio]
  std::vector<std::vector<SmoothField>> shadow_;  // [ap][radio]
  OffsetTable offsets_;
  TwoSidedRatioSampler two_sided_;
  std::unordered_map<MacAddress, BssidRef, MacHash> bssids_;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_SIM_WORLD_H_
