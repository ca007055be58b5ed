// The replay backend of the Radio port (DESIGN.md sec. 4): recorded scans arrive at their times by
// themselves; a ranging request at time t is answered by the first unused range event at or after
// t, with the recorded result for each requested BSSID present there and no_response for the
// others. Unrequested results are dropped, so with a dense recording AP selection matters during
// replay.
#ifndef RTTLOC_CORE_REPLAY_RADIO_H_
#define RTTLOC_CORE_REPLAY_RADIO_H_

#include <optional>
#include <string>

#include "core/radio.h"
#include "core/replay.h"

namespace rttloc::core {

class ReplayRadio final : public Radio {
 public:
  // Capabilities follow the recording: a mode (or DFS ranging) is offered if it holds a success of
  // it.
  explicit ReplayRadio(Replay replay);

  RadioCapabilities Capabilities() const override { return capabilities_; }
  Result<void> StartRanging(const RangeRequest& request, double now_s) override;
  Result<void> StartScan(double now_s) override;
  bool RangingInFlight() const override { return pending_.has_value(); }
  std::optional<double> NextEventTime() const override;
  std::vector<RadioEvent> Poll(double now_s) override;
  bool Finished() const override;
  bool ScansExhausted() const override { return next_scan_ >= replay_.scans.size(); }
  bool RangesExhausted(double now_s) const override {
    return replay_.ranges.empty() || replay_.ranges.back().t_s < now_s;
  }

  const Replay& replay() const { return replay_; }
  // The Wi-Fi device of the recording's latest device event polled (Replay::FirstDevice before
  // the first poll); empty when the recording does not say.
  const std::string& device() const { return device_; }

 private:
  Replay replay_;
  RadioCapabilities capabilities_;
  size_t next_scan_ = 0;
  size_t next_range_ = 0;  // first range event not yet used
  std::optional<RangeEvent> pending_;
  std::string device_;
  size_t next_device_ = 0;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_REPLAY_RADIO_H_
