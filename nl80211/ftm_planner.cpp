#include "nl80211/ftm_planner.h"

#include <linux/nl80211.h>

#include <algorithm>
#include <cmath>

namespace rttloc::nl80211 {
namespace {

using core::ErrorCode;
using core::MakeError;
using core::RangeResult;
using core::RangeStatus;

constexpr double kSpeedOfLightMps = 299792458.0;

std::string Seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.0f s", std::max(0.0, s));
  return text;
}

// The sub-channel of `width_mhz` containing `primary_mhz` inside a wider channel centred at
// `center_mhz` with `wide_mhz`: channels nest on aligned boundaries.
int SubChannelCenter(int primary_mhz, int center_mhz, int wide_mhz, int width_mhz) {
  const int edge = center_mhz - wide_mhz / 2;
  const int index = (primary_mhz - edge) / width_mhz;
  return edge + index * width_mhz + width_mhz / 2;
}

bool PreambleFits(Preamble p, ChanWidth w) {
  switch (p) {
    case Preamble::kLegacy:
      return w == ChanWidth::k20NoHt;
    case Preamble::kHt:
      return w == ChanWidth::k20 || w == ChanWidth::k40;
    case Preamble::kVht:
      return w == ChanWidth::k20 || w == ChanWidth::k40 || w == ChanWidth::k80 ||
             w == ChanWidth::k80P80 || w == ChanWidth::k160;
    case Preamble::kHe:
      return w == ChanWidth::k20 || w == ChanWidth::k40 || w == ChanWidth::k80 ||
             w == ChanWidth::k80P80 || w == ChanWidth::k160;
    case Preamble::kDmg:
      return false;
  }
  return false;
}

RangeResult Answer(const core::RangeTarget& target, RangeStatus status, std::string reason) {
  RangeResult r;
  r.bssid = target.bssid;
  r.status = status;
  r.reason = std::move(reason);
  r.mode = target.mode;
  r.freq_mhz = target.freq_mhz;
  r.bw_mhz = target.bw_mhz;
  return r;
}

}  // namespace

std::optional<std::string> PeerBackoff::HeldReason(const core::MacAddress& bssid,
                                                   double now_s) const {
  auto it = entries_.find(bssid);
  if (it == entries_.end() || now_s >= it->second.hold_until_s) return std::nullopt;
  return "backed off after " + it->second.reason + " (retry in " +
         Seconds(it->second.hold_until_s - now_s) + ")";
}

void PeerBackoff::OnSuccess(const core::MacAddress& bssid) { entries_.erase(bssid); }

int PeerBackoff::Failures(const core::MacAddress& bssid) const {
  auto it = entries_.find(bssid);
  return it == entries_.end() ? 0 : it->second.failures;
}

void PeerBackoff::OnFailure(const core::MacAddress& bssid, std::optional<uint32_t> fail_reason,
                            std::optional<uint32_t> busy_retry_s, double now_s) {
  Entry& e = entries_[bssid];
  if (fail_reason == NL80211_PMSR_FTM_FAILURE_PEER_BUSY) {
    if (busy_retry_s && *busy_retry_s > 0) {
      e.hold_until_s = now_s + *busy_retry_s;
      e.reason = "peer_busy";
    }
    return;
  }
  const bool unspecified = fail_reason == NL80211_PMSR_FTM_FAILURE_UNSPECIFIED;
  const bool counts = !fail_reason || *fail_reason == NL80211_PMSR_FTM_FAILURE_NO_RESPONSE ||
                      *fail_reason == NL80211_PMSR_FTM_FAILURE_PEER_NOT_CAPABLE ||
                      *fail_reason == NL80211_PMSR_FTM_FAILURE_REJECTED;
  if (unspecified) {
    if (++e.unspecified < options_.unspecified_before_backoff) return;
  } else if (!counts) {
    return;
  }
  ++e.failures;
  const double hold = std::min(options_.max_s, options_.base_s * std::pow(2.0, e.failures - 1));
  e.hold_until_s = now_s + hold;
  e.reason = std::string(fail_reason ? FtmFailureName(*fail_reason) : "timeout") + " (" +
             std::to_string(e.failures) + (e.failures == 1 ? " time)" : " times)");
}

core::Result<ChannelChoice> ChooseChannel(const BssInfo& bss, const FtmCapabilities& caps) {
  const int primary = bss.bss.freq_mhz;
  // Candidate widths from the AP's operating width down to 20 MHz.
  std::vector<ChannelChoice> widths;
  const int ap_center = bss.center_freq1_mhz ? bss.center_freq1_mhz : primary;
  auto add = [&](ChanWidth w, int cf1, int cf2) {
    widths.push_back({w, cf1, cf2, Preamble::kLegacy});
  };
  switch (bss.width) {
    case ChanWidth::k320:
    case ChanWidth::k160:
      if (bss.width == ChanWidth::k160) add(ChanWidth::k160, ap_center, 0);
      add(ChanWidth::k80, SubChannelCenter(primary, ap_center, ChanWidthMhz(bss.width), 80), 0);
      add(ChanWidth::k40, SubChannelCenter(primary, ap_center, ChanWidthMhz(bss.width), 40), 0);
      break;
    case ChanWidth::k80P80:
      add(ChanWidth::k80P80, bss.center_freq1_mhz, bss.center_freq2_mhz);
      [[fallthrough]];
    case ChanWidth::k80:
      add(ChanWidth::k80, ap_center, 0);
      add(ChanWidth::k40, SubChannelCenter(primary, ap_center, 80, 40), 0);
      break;
    case ChanWidth::k40:
      add(ChanWidth::k40, ap_center, 0);
      break;
    default:
      break;
  }
  if (bss.ht || bss.vht || bss.he) add(ChanWidth::k20, primary, 0);
  add(ChanWidth::k20NoHt, primary, 0);

  std::vector<Preamble> preambles;
  if (bss.he) preambles.push_back(Preamble::kHe);
  if (bss.vht) preambles.push_back(Preamble::kVht);
  if (bss.ht) preambles.push_back(Preamble::kHt);
  preambles.push_back(Preamble::kLegacy);

  for (ChannelChoice choice : widths) {
    if (!caps.HasBandwidth(choice.width)) continue;
    for (Preamble p : preambles) {
      if (caps.HasPreamble(p) && PreambleFits(p, choice.width)) {
        choice.preamble = p;
        if (choice.width == ChanWidth::k20 || choice.width == ChanWidth::k20NoHt)
          choice.center_freq1_mhz = 0;
        return choice;
      }
    }
  }
  return MakeError(ErrorCode::kUnsupported,
                   "no FTM bandwidth and preamble of the initiator fits the AP's " +
                       std::string(ChanWidthName(bss.width)) + " MHz channel");
}

uint32_t BatchTimeoutMs(size_t peers) { return static_cast<uint32_t>(1000 + 250 * peers); }

FtmPlan PlanFtm(const core::RangeRequest& request, const FtmCapabilities& caps,
                const BssLookup& bss, const PeerBackoff& backoff, double now_s) {
  FtmPlan plan;
  std::vector<PlannedPeer> peers;
  const int max_ftms = static_cast<int>(caps.max_ftms_per_burst.value_or(31));
  for (const core::RangeTarget& target : request.targets) {
    if (target.mode == core::RangingMode::kOneSided && !caps.one_sided) {
      plan.answered.push_back(
          Answer(target, RangeStatus::kFailed,
                 "one-sided RTT is not offered by this driver (no upstream nl80211 "
                 "driver offers it)"));
      continue;
    }
    if (auto held = backoff.HeldReason(target.bssid, now_s)) {
      plan.answered.push_back(Answer(target, RangeStatus::kNoResponse, *held));
      continue;
    }
    BssInfo info;
    if (auto it = bss.find(target.bssid); it != bss.end()) {
      info = it->second;
    } else if (target.freq_mhz > 0) {
      info.bss.bssid = target.bssid;  // not scanned by us: 20 MHz on the given frequency
      info.bss.freq_mhz = target.freq_mhz;
    } else {
      plan.answered.push_back(Answer(target, RangeStatus::kFailed, "not in the scan results"));
      continue;
    }
    auto channel = ChooseChannel(info, caps);
    if (!channel) {
      plan.answered.push_back(Answer(target, RangeStatus::kFailed, channel.error().message));
      continue;
    }
    PlannedPeer peer;
    peer.target = target;
    peer.target.freq_mhz = info.bss.freq_mhz;
    peer.target.bw_mhz = ChanWidthMhz(channel->width);
    FtmPeerRequest& r = peer.request;
    r.addr = target.bssid;
    r.freq_mhz = info.bss.freq_mhz;
    r.width = channel->width;
    r.center_freq1_mhz = channel->center_freq1_mhz;
    r.center_freq2_mhz = channel->center_freq2_mhz;
    r.preamble = channel->preamble;
    r.asap = caps.asap;  // a capability offers ASAP, non-ASAP or both: prefer ASAP (one burst now)
    r.num_bursts_exp = 0;
    r.ftms_per_burst =
        static_cast<uint8_t>(std::clamp(request.burst_size, 1, std::max(1, max_ftms)));
    peers.push_back(peer);
  }
  const size_t per_batch = std::max<uint32_t>(1, caps.max_peers);
  for (size_t i = 0; i < peers.size(); i += per_batch) {
    plan.batches.emplace_back(
        peers.begin() + static_cast<long>(i),
        peers.begin() + static_cast<long>(std::min(peers.size(), i + per_batch)));
  }
  return plan;
}

core::RangeResult ToRangeResult(const PmsrPeerResult& peer, const PlannedPeer& planned,
                                int burst_size) {
  RangeResult r = Answer(planned.target, RangeStatus::kFailed, "");
  if (peer.rssi_avg_half_dbm) r.rssi_dbm = *peer.rssi_avg_half_dbm / 2.0;
  switch (peer.status) {
    case NL80211_PMSR_STATUS_SUCCESS: {
      if (peer.dist_avg_mm) {
        r.dist_m = *peer.dist_avg_mm / 1000.0;
      } else if (peer.rtt_avg_ps) {
        r.dist_m = *peer.rtt_avg_ps * 1e-12 * kSpeedOfLightMps / 2.0;
      } else {
        r.reason = "success without RTT_AVG or DIST_AVG";
        return r;
      }
      if (peer.dist_variance_mm2) {
        r.dist_sd_m = std::sqrt(static_cast<double>(*peer.dist_variance_mm2)) / 1000.0;
      } else if (peer.rtt_variance_ps2) {
        r.dist_sd_m =
            std::sqrt(static_cast<double>(*peer.rtt_variance_ps2)) * 1e-12 * kSpeedOfLightMps / 2.0;
      }
      r.status = RangeStatus::kSuccess;
      // iwlwifi fills neither count: assume the burst we asked for.
      r.attempts = static_cast<int>(peer.attempts.value_or(static_cast<uint32_t>(burst_size)));
      r.successes = static_cast<int>(peer.successes.value_or(static_cast<uint32_t>(r.attempts)));
      r.successes = std::min(r.successes, r.attempts);
      return r;
    }
    case NL80211_PMSR_STATUS_TIMEOUT:
      r.status = RangeStatus::kNoResponse;
      r.reason = "timeout";
      break;
    case NL80211_PMSR_STATUS_REFUSED:
      r.reason = "refused by the device";
      break;
    case NL80211_PMSR_STATUS_FAILURE: {
      const uint32_t reason = peer.fail_reason.value_or(NL80211_PMSR_FTM_FAILURE_UNSPECIFIED);
      if (reason == NL80211_PMSR_FTM_FAILURE_NO_RESPONSE) {
        r.status = RangeStatus::kNoResponse;
        r.reason = "no_response";
      } else {
        r.reason = FtmFailureName(reason);
        if (reason == NL80211_PMSR_FTM_FAILURE_PEER_BUSY && peer.busy_retry_s) {
          r.reason += " (retry in " + std::to_string(*peer.busy_retry_s) + " s)";
        }
      }
      break;
    }
    default:
      r.reason = "unknown status " + std::to_string(peer.status);
      break;
  }
  r.attempts = static_cast<int>(peer.attempts.value_or(static_cast<uint32_t>(burst_size)));
  r.successes = 0;
  return r;
}

}  // namespace rttloc::nl80211
