#include "core/replay_session.h"

namespace rttloc::core {

Result<std::unique_ptr<ReplaySession>> ReplaySession::Create(const Site& site, Replay replay,
                                                             const PipelineOptions& pipeline,
                                                             const LocatorOptions& locator,
                                                             std::function<double()> clock_ms) {
  RTTLOC_RETURN_IF_ERROR(locator.Validate());
  RTTLOC_ASSIGN_OR_RETURN(std::unique_ptr<Pipeline> created, Pipeline::Create(site, pipeline));
  return std::unique_ptr<ReplaySession>(
      new ReplaySession(std::move(created), std::move(replay), locator, std::move(clock_ms)));
}

ReplaySession::ReplaySession(std::unique_ptr<Pipeline> pipeline, Replay replay,
                             const LocatorOptions& locator, std::function<double()> clock_ms)
    : pipeline_(std::move(pipeline)),
      truth_(replay.truth),
      radio_(std::move(replay)),
      locator_(*pipeline_, radio_, locator, std::move(clock_ms)) {}

bool ReplaySession::Run(double until_s, bool stop_at_device_change) {
  const std::string device_at_start = stop_at_device_change ? radio_.device() : std::string();
  int stuck = 0;  // Advance calls without the clock moving: a scheduling bug must not hang a tool
  while (true) {
    const std::optional<double> wakeup = locator_.NextWakeup();
    if (!wakeup) return false;
    if (*wakeup > until_s) return true;
    stuck = *wakeup > now_s_ ? 0 : stuck + 1;
    if (stuck > 1000) {
      radio_errors_.push_back(MakeError(ErrorCode::kInternal, "replay clock stopped advancing"));
      return false;
    }
    now_s_ = std::max(now_s_, *wakeup);
    LocatorStep step = locator_.Advance(now_s_);
    for (Fix& fix : step.fixes) {
      ScoredFix scored;
      scored.truth = truth_.TruthAt(fix.t_s);
      if (scored.truth) scored.error_m = HorizontalErrorM(fix.position_m, *scored.truth);
      scored.fix = std::move(fix);
      fixes_.push_back(std::move(scored));
    }
    update_ms_.insert(update_ms_.end(), step.update_ms.begin(), step.update_ms.end());
    for (Error& error : step.errors) radio_errors_.push_back(std::move(error));
    if (stop_at_device_change && radio_.device() != device_at_start) return true;
  }
}

std::vector<double> ReplaySession::Errors() const {
  std::vector<double> errors;
  for (const ScoredFix& scored : fixes_) {
    if (scored.truth) errors.push_back(scored.error_m);
  }
  return errors;
}

}  // namespace rttloc::core
