// Drives a Pipeline from a Radio in time: scans at the scan interval, ranging requests at the
// update rate (never more than one in flight: the next goes out at the later of the next tick and
// the previous answer), results into the pipeline. Passive: the host calls Advance(now) at
// NextWakeup() (and, for a real radio, whenever its socket is readable). The daemon runs it in real
// time, the evaluator on a virtual clock as fast as the CPU allows.
#ifndef RTTLOC_CORE_LOCATOR_H_
#define RTTLOC_CORE_LOCATOR_H_

#include <functional>
#include <optional>
#include <vector>

#include "core/pipeline.h"
#include "core/radio.h"

namespace rttloc::core {

struct LocatorOptions {
  double rate_hz = 4.0;
  double scan_interval_s = 3.0;
  Result<void> Validate() const;
};

struct LocatorStep {
  std::vector<Fix> fixes;
  std::vector<double> update_ms;  // processing time of each range event (when a clock is given)
  size_t scans = 0;               // scan events fed to the pipeline
  size_t requests = 0;            // ranging requests sent
  std::vector<Error> errors;      // radio refusals, for the host to log
};

class Locator {
 public:
  // `processing_clock_ms` (optional) measures how long each range event takes to process; core/
  // never reads a clock itself.
  Locator(Pipeline& pipeline, Radio& radio, const LocatorOptions& options,
          std::function<double()> processing_clock_ms = {});

  // When Advance should next be called; nullopt once the radio has finished and nothing is due.
  std::optional<double> NextWakeup() const;
  LocatorStep Advance(double now_s);
  bool Finished() const { return radio_.Finished() && exhausted_; }

 private:
  // Tells the pipeline whether the radio can range now ([Ranging] Ftm=auto).
  void FollowCapabilities();

  Pipeline& pipeline_;
  Radio& radio_;
  LocatorOptions options_;
  std::function<double()> clock_ms_;
  std::optional<double> next_range_s_;
  std::optional<double> next_scan_s_;
  bool exhausted_ = false;  // the radio has no more answers to give (end of a recording)
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_LOCATOR_H_
