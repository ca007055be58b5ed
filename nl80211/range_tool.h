// One-shot use of the backend for command-line tools (`rttlocctl range`, the kernel-test probe):
// wait until the device is known, scan, range once, print like `iw dev X measurement ftm_request`
// but with signed RSSI and metres. Blocks in poll(2): for tools only, never for the daemon.
#ifndef RTTLOC_NL80211_RANGE_TOOL_H_
#define RTTLOC_NL80211_RANGE_TOOL_H_

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "core/ranging.h"
#include "core/result.h"
#include "nl80211/nl80211_radio.h"

namespace rttloc::nl80211 {

double BoottimeSeconds();  // CLOCK_BOOTTIME, the backend's clock

// Runs the radio's loop until `done` holds or `timeout_s` passes; returns the events seen.
std::vector<core::RadioEvent> RunUntil(
    Nl80211Radio& radio, double timeout_s,
    const std::function<bool(const std::vector<core::RadioEvent>&)>& done);

// Waits for discovery (the device list and capabilities): true once the radio knows its device.
bool WaitForDevice(Nl80211Radio& radio, double timeout_s);

core::Result<core::ScanEvent> ScanOnce(Nl80211Radio& radio, double timeout_s);
core::Result<core::RangeEvent> RangeOnce(Nl80211Radio& radio, const core::RangeRequest& request,
                                         double timeout_s);
core::Result<core::RangeEvent> RawRangeOnce(Nl80211Radio& radio, const PmsrStartRequest& request,
                                            double timeout_s);

// "Peer 02:00:00:00:00:00: status=success @12.345678 s [boottime]" then one indented line of
// measurements per peer.
std::string FormatRangeEvent(const core::RangeEvent& event);
std::string FormatDevice(const Nl80211Radio& radio);

// `rttlocctl range`'s exit codes (docs/daemon.md).
enum RangeExit : int {
  kRangeExitMeasured = 0,    // at least one peer was measured
  kRangeExitNoRequest = 1,   // no device, no initiator, or no answer to the request
  kRangeExitBadBssid = 2,    // an argument is not a BSSID
  kRangeExitAllFailed = 3,   // results came, none a success (failed or no response)
  kRangeExitNeedsAdmin = 4,  // the kernel refused with EPERM: no CAP_NET_ADMIN
};

// `rttlocctl range [--interface IF] BSSID...`: opens the interface itself (CAP_NET_ADMIN, like
// `iw ... measurement ftm_request`), scans so the channels are known, ranges once and prints the
// results to `out`; errors go to `err`, one line each. Returns a RangeExit.
int RangeCommand(const std::string& interface, const std::vector<std::string>& bssids,
                 int burst_size, FILE* out, FILE* err);
// The same over any transport (the fake kernel in tests).
int RangeCommand(std::unique_ptr<ChannelFactory> factory, const std::string& interface,
                 const std::vector<std::string>& bssids, int burst_size, FILE* out, FILE* err);

}  // namespace rttloc::nl80211

#endif  // RTTLOC_NL80211_RANGE_TOOL_H_
