// The closed-loop simulated radio (DESIGN.md sec. 1, the "sim" backend): a walker that goes round
// a scenario forever and a SimWorld that answers ranging requests and scans for where the walker
// is when they complete. Ranging takes 2 ms plus 15-25 ms per target; a scan 2.5-3.5 s. DFS
// targets fail (the initiator cannot range there), unknown BSSIDs fail, targets on the wrong
// channel get no response. Deterministic for a given seed and call sequence.
#ifndef RTTLOC_CORE_SIM_SIM_RADIO_H_
#define RTTLOC_CORE_SIM_SIM_RADIO_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "core/radio.h"
#include "core/sim/scenario.h"
#include "core/sim/sim_world.h"
#include "core/sim/walker.h"

namespace rttloc::core {

struct SimRadioOptions {
  uint64_t seed = 1;
  int walk = 1;
  double start_time_s = 0.0;   // the walk starts at this time of the host's clock
  bool ftm_responders = true;  // APs also answer two-sided (802.11mc) requests
  double history_s = 3600.0;   // how far back TruthAt remembers
};

class SimRadio final : public Radio, public TruthSource {
 public:
  SimRadio(Scenario scenario, const SimRadioOptions& options);

  RadioCapabilities Capabilities() const override;
  Result<void> StartRanging(const RangeRequest& request, double now_s) override;
  Result<void> StartScan(double now_s) override;
  bool RangingInFlight() const override { return pending_range_.has_value(); }
  std::optional<double> NextEventTime() const override;
  std::vector<RadioEvent> Poll(double now_s) override;
  bool Finished() const override { return false; }

  // The walker's position; nullopt for times older than history_s before the last Poll.
  std::optional<TruthEvent> TruthAt(double t_s) const override;

  const SimWorld& world() const { return world_; }

 private:
  RangeResult ResultTemplate(const RangeTarget& target) const;

  SimWorld world_;
  SimRadioOptions options_;
  // Extended lazily, also from the const TruthAt; positions depend only on the walk's seed.
  mutable Walker walker_;
  Rng range_rng_;
  Rng scan_rng_;
  std::optional<RangeEvent> pending_range_;
  std::optional<ScanEvent> pending_scan_;
};

Result<std::unique_ptr<SimRadio>> MakeSimRadio(std::string_view scenario,
                                               const ScenarioOptions& scenario_options,
                                               const SimRadioOptions& options);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_SIM_RADIO_H_
