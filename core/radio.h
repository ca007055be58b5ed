// The Radio port: what the pipeline's host asks of a Wi-Fi device, and what comes back. Backends:
// replay (answers from a recording), sim (a simulated walk, closed loop), nl80211 (real NICs).
// Radios are passive: the host asks, then polls for events when the radio says they are due (or,
// for nl80211, when its socket is readable). Time is passed in, in seconds of a monotonic clock.
#ifndef RTTLOC_CORE_RADIO_H_
#define RTTLOC_CORE_RADIO_H_

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/ranging.h"
#include "core/result.h"

namespace rttloc::core {

struct RadioCapabilities {
  int max_peers = 10;          // targets per ranging request
  bool can_range_dfs = false;  // whether the initiator may range on DFS channels
  bool one_sided = true;       // modes the initiator offers
  bool two_sided = true;
  std::vector<int> bandwidths_mhz = {20, 40, 80};
};

// One thing a radio reports: a scan's results or a ranging request's results.
using RadioEvent = std::variant<ScanEvent, RangeEvent>;

class Radio {
 public:
  virtual ~Radio() = default;
  Radio(const Radio&) = delete;
  Radio& operator=(const Radio&) = delete;

  virtual RadioCapabilities Capabilities() const = 0;

  // Starts ranging to the request's targets; the results arrive later as one RangeEvent holding a
  // result for every target. One request at a time: kBusy while one is in flight.
  virtual Result<void> StartRanging(const RangeRequest& request, double now_s) = 0;
  // Asks for a scan; its results arrive as a ScanEvent. Recordings scan on their own and accept
  // this without doing anything.
  virtual Result<void> StartScan(double now_s) = 0;
  virtual bool RangingInFlight() const = 0;

  // When the next event will be due, if the radio knows (replay, sim); nullopt if nothing pending.
  virtual std::optional<double> NextEventTime() const = 0;
  // Takes the events due at or before `now_s`, in time order.
  virtual std::vector<RadioEvent> Poll(double now_s) = 0;
  // True once a recording has nothing more to give.
  virtual bool Finished() const = 0;
  // True once a recording has no scan left to give: a host that does not range (RSSI only) is
  // then done.
  virtual bool ScansExhausted() const { return false; }
  // True when a recording has no range event at or after `now_s`: no request can be answered.
  virtual bool RangesExhausted(double /*now_s*/) const { return false; }

 protected:
  Radio() = default;
};

// Where the device really was (recordings and simulations know; real radios do not).
class TruthSource {
 public:
  virtual ~TruthSource() = default;
  virtual std::optional<TruthEvent> TruthAt(double t_s) const = 0;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_RADIO_H_
