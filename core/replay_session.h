// One replay run through the same Pipeline and Locator as the daemon, on a virtual clock that jumps
// from event to event: what `rttloc evaluate`, `rttloc render` and the replay regression tests use.
#ifndef RTTLOC_CORE_REPLAY_SESSION_H_
#define RTTLOC_CORE_REPLAY_SESSION_H_

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/evaluation.h"
#include "core/locator.h"
#include "core/pipeline.h"
#include "core/replay_radio.h"

namespace rttloc::core {

struct ScoredFix {
  Fix fix;
  std::optional<TruthEvent> truth;  // truth at the fix's time, when the replay has it
  double error_m = 0.0;             // horizontal, when truth is known
};

class ReplaySession {
 public:
  // `clock_ms` (optional) times each epoch's processing for the update_ms statistics.
  static Result<std::unique_ptr<ReplaySession>> Create(const Site& site, Replay replay,
                                                       const PipelineOptions& pipeline,
                                                       const LocatorOptions& locator,
                                                       std::function<double()> clock_ms = {});

  // Runs until the virtual clock passes `until_s` (or the recording ends); returns false at the
  // end.
  bool RunUntil(double until_s) { return Run(until_s, false); }
  void RunToEnd() { RunUntil(1e300); }
  // Runs until the recording's Wi-Fi device (its device lines) changes, after the step that read
  // the change, as rttlocd would see it; returns false at the end.
  bool RunToDeviceChange() { return Run(1e300, true); }

  const std::vector<ScoredFix>& fixes() const { return fixes_; }
  const std::vector<double>& update_ms() const { return update_ms_; }
  std::vector<double> Errors() const;  // of the fixes that have truth
  const std::vector<Error>& radio_errors() const { return radio_errors_; }
  const Pipeline& pipeline() const { return *pipeline_; }
  Pipeline& pipeline() { return *pipeline_; }  // to restore offsets before running, say
  double now_s() const { return now_s_; }
  // The Wi-Fi device the recording is at; empty when it does not say.
  const std::string& device() const { return radio_.device(); }

 private:
  ReplaySession(std::unique_ptr<Pipeline> pipeline, Replay replay, const LocatorOptions& locator,
                std::function<double()> clock_ms);
  bool Run(double until_s, bool stop_at_device_change);

  std::unique_ptr<Pipeline> pipeline_;
  TruthTrack truth_;
  ReplayRadio radio_;
  Locator locator_;
  double now_s_ = 0.0;
  std::vector<ScoredFix> fixes_;
  std::vector<double> update_ms_;
  std::vector<Error> radio_errors_;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_REPLAY_SESSION_H_
