#include "core/locator.h"

#include <algorithm>

namespace rttloc::core {

Result<void> LocatorOptions::Validate() const {
  if (!(rate_hz > 0.0 && rate_hz <= 100.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "update rate must be in (0, 100] Hz");
  }
  if (!(scan_interval_s >= 0.5 && scan_interval_s <= 3600.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "scan interval must be 0.5..3600 s");
  }
  return Ok();
}

Locator::Locator(Pipeline& pipeline, Radio& radio, const LocatorOptions& options,
                 std::function<double()> processing_clock_ms)
    : pipeline_(pipeline),
      radio_(radio),
      options_(options),
      clock_ms_(std::move(processing_clock_ms)) {}

std::optional<double> Locator::NextWakeup() const {
  std::optional<double> next = radio_.NextEventTime();
  auto consider = [&next](const std::optional<double>& t) {
    if (t) next = next ? std::min(*next, *t) : *t;
  };
  if (!exhausted_) {
    if (!radio_.RangingInFlight() && pipeline_.ftm_active()) consider(next_range_s_);
    consider(next_scan_s_);
  }
  if (!next_range_s_ && !exhausted_) return next.value_or(0.0);  // never advanced: start now
  if (!next && radio_.Finished()) return std::nullopt;
  return next;
}

void Locator::FollowCapabilities() {
  if (pipeline_.options().ftm != FtmUse::kAuto) return;
  const RadioCapabilities capabilities = radio_.Capabilities();
  pipeline_.SetRadioCanRange(capabilities.one_sided || capabilities.two_sided);
}

LocatorStep Locator::Advance(double now_s) {
  LocatorStep step;
  if (!next_range_s_) next_range_s_ = now_s;
  if (!next_scan_s_) next_scan_s_ = now_s;
  FollowCapabilities();

  for (RadioEvent& event : radio_.Poll(now_s)) {
    if (auto* scan = std::get_if<ScanEvent>(&event)) {
      const double start_ms = clock_ms_ ? clock_ms_() : 0.0;
      std::optional<Fix> fix = pipeline_.OnScan(*scan);  // a fix only without FTM
      if (clock_ms_ && fix) step.update_ms.push_back(clock_ms_() - start_ms);
      if (fix) step.fixes.push_back(std::move(*fix));
      ++step.scans;
      continue;
    }
    const RangeEvent& range = std::get<RangeEvent>(event);
    const double start_ms = clock_ms_ ? clock_ms_() : 0.0;
    std::optional<Fix> fix = pipeline_.OnRange(range);
    if (clock_ms_ && fix) step.update_ms.push_back(clock_ms_() - start_ms);
    if (fix) step.fixes.push_back(std::move(*fix));
  }
  FollowCapabilities();  // the poll may have found the device, or lost it
  if (exhausted_) return step;

  if (now_s >= *next_scan_s_) {
    if (auto started = radio_.StartScan(now_s); !started) step.errors.push_back(started.error());
    next_scan_s_ = now_s + options_.scan_interval_s;
  }
  if (!pipeline_.ftm_active()) {
    // Scans only: a recording is done when it has no scan left to give.
    if (radio_.Finished() || (!radio_.NextEventTime() && radio_.ScansExhausted())) {
      exhausted_ = true;
    }
    return step;
  }
  if (now_s >= *next_range_s_ && !radio_.RangingInFlight()) {
    const double period_s = 1.0 / options_.rate_hz;
    // On time: the next tick. Late (the answer came after the tick): one period from now.
    next_range_s_ =
        *next_range_s_ + period_s > now_s ? *next_range_s_ + period_s : now_s + period_s;
    RangeRequest request = pipeline_.NextRequest(now_s, radio_.Capabilities());
    if (!request.targets.empty()) {
      auto started = radio_.StartRanging(request, now_s);
      if (started) {
        ++step.requests;
      } else if (started.error().code == ErrorCode::kNotFound) {
        exhausted_ = true;  // a recording with nothing left to answer
      } else {
        step.errors.push_back(started.error());
      }
    } else if (radio_.Finished() || radio_.RangesExhausted(now_s)) {
      // Nothing to ask, and a recording that could not answer anyway (say, of APs that the site
      // does not have): without this the clock would tick on for ever.
      exhausted_ = true;
    }
  }
  return step;
}

}  // namespace rttloc::core
