// From a ranging request to PEER_MEASUREMENT_START requests: picks each target's channel (primary
// frequency, width and centre frequencies from the scan's HT/VHT/HE Operation), a width and a
// preamble within the initiator's FTM capability, ASAP or not, FTMs per burst; splits the targets
// into requests of at most MAX_PEERS; answers at once for targets that cannot be sent (one-sided
// mode without a driver for it, not in any scan, backed off). And the per-BSSID backoff that
// follows no-response / not-capable failures and honours BUSY_RETRY_TIME.
#ifndef RTTLOC_NL80211_FTM_PLANNER_H_
#define RTTLOC_NL80211_FTM_PLANNER_H_

#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/mac.h"
#include "core/ranging.h"
#include "core/result.h"
#include "nl80211/codec.h"

namespace rttloc::nl80211 {

struct BackoffOptions {
  double base_s = 5.0;                 // first hold after a no-response / not-capable result
  double max_s = 300.0;                // holds double up to this
  int unspecified_before_backoff = 2;  // iwlwifi reports most failures as UNSPECIFIED
};

class PeerBackoff {
 public:
  explicit PeerBackoff(BackoffOptions options = {}) : options_(options) {}

  // Why `bssid` is held at `now_s`, or nullopt when it may be ranged.
  std::optional<std::string> HeldReason(const core::MacAddress& bssid, double now_s) const;
  void OnSuccess(const core::MacAddress& bssid);
  // A FAILURE / TIMEOUT result: `fail_reason` is enum nl80211_peer_measurement_ftm_failure_reasons
  // (nullopt for a timeout), `busy_retry_s` the peer's BUSY_RETRY_TIME.
  void OnFailure(const core::MacAddress& bssid, std::optional<uint32_t> fail_reason,
                 std::optional<uint32_t> busy_retry_s, double now_s);
  int Failures(const core::MacAddress& bssid) const;

 private:
  struct Entry {
    int failures = 0;     // consecutive no-response / not-capable / timeout
    int unspecified = 0;  // consecutive UNSPECIFIED
    double hold_until_s = 0.0;
    std::string reason;
  };
  BackoffOptions options_;
  std::unordered_map<core::MacAddress, Entry, core::MacHash> entries_;
};

struct ChannelChoice {
  ChanWidth width = ChanWidth::k20NoHt;
  int center_freq1_mhz = 0;
  int center_freq2_mhz = 0;
  Preamble preamble = Preamble::kLegacy;
};

// The widest width at or below the AP's operating width that the capability offers, with a
// preamble it offers for that width (HE, VHT, HT, legacy in the order the AP supports them).
core::Result<ChannelChoice> ChooseChannel(const BssInfo& bss, const FtmCapabilities& caps);

struct PlanOptions {
  std::optional<uint32_t> timeout_ms;  // NL80211_ATTR_TIMEOUT; nullopt = computed per request
  bool request_ap_tsf = false;
};

struct PlannedPeer {
  core::RangeTarget target;
  FtmPeerRequest request;
};

struct FtmPlan {
  std::vector<std::vector<PlannedPeer>> batches;  // each at most MAX_PEERS
  std::vector<core::RangeResult> answered;        // targets not sent, with the reason
};

using BssLookup = std::unordered_map<core::MacAddress, BssInfo, core::MacHash>;

FtmPlan PlanFtm(const core::RangeRequest& request, const FtmCapabilities& caps,
                const BssLookup& bss, const PeerBackoff& backoff, double now_s);

// The timeout the kernel is told for a batch: 1 s plus 250 ms per peer (iwlwifi rounds up to 100 ms
// units); rttloc's own watchdog adds a margin on top.
uint32_t BatchTimeoutMs(size_t peers);

// A PMSR peer result as a core result (distance from DIST_AVG, else RTT_AVG x c/2; spread from the
// variance; RSSI_AVG in 1/2 dBm as the uapi defines it).
core::RangeResult ToRangeResult(const PmsrPeerResult& peer, const PlannedPeer& planned,
                                int burst_size);

}  // namespace rttloc::nl80211

#endif  // RTTLOC_NL80211_FTM_PLANNER_H_
