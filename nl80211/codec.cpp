#include "nl80211/codec.h"

#include <linux/nl80211.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace rttloc::nl80211 {
namespace {

using core::ErrorCode;
using core::MakeError;
using K = AttrKind;

std::string Where(const char* what, uint8_t cmd) {
  return std::string(CommandName(cmd)) + " " + what;
}

// Children of an indexed array nest (their types are indices and carry no meaning).
core::Result<std::vector<ByteView>> ArrayItems(ByteView nest, std::string_view where) {
  RTTLOC_ASSIGN_OR_RETURN(auto items, SplitAttrs(nest, where));
  std::vector<ByteView> out;
  out.reserve(items.size());
  for (const RawAttr& item : items) out.push_back(item.payload);
  return out;
}

core::Result<ChanWidth> ToChanWidth(uint32_t raw, std::string_view where) {
  switch (raw) {
    case 0:
    case 1:
    case 2:
    case 3:
    case 4:
    case 5:
    case 6:
    case 7:
    case 13:
      return static_cast<ChanWidth>(raw);
    default:
      return MakeError(ErrorCode::kParse,
                       std::string(where) + ": unknown channel width " + std::to_string(raw));
  }
}

constexpr AttrRule kWiphyRules[] = {
    {NL80211_ATTR_WIPHY, K::kU32, "NL80211_ATTR_WIPHY", true},
    {NL80211_ATTR_WIPHY_NAME, K::kString, "NL80211_ATTR_WIPHY_NAME", false, false, 64},
    {NL80211_ATTR_EXT_FEATURES, K::kBinary, "NL80211_ATTR_EXT_FEATURES", false, false, 64},
    {NL80211_ATTR_PEER_MEASUREMENTS, K::kNested, "NL80211_ATTR_PEER_MEASUREMENTS"},
};

constexpr AttrRule kPmsrCapaRules[] = {
    {NL80211_PMSR_ATTR_MAX_PEERS, K::kU32, "NL80211_PMSR_ATTR_MAX_PEERS", true},
    {NL80211_PMSR_ATTR_REPORT_AP_TSF, K::kFlag, "NL80211_PMSR_ATTR_REPORT_AP_TSF"},
    {NL80211_PMSR_ATTR_RANDOMIZE_MAC_ADDR, K::kFlag, "NL80211_PMSR_ATTR_RANDOMIZE_MAC_ADDR"},
    {NL80211_PMSR_ATTR_TYPE_CAPA, K::kNested, "NL80211_PMSR_ATTR_TYPE_CAPA"},
};
constexpr AttrRule kTypeCapaRules[] = {
    {NL80211_PMSR_TYPE_FTM, K::kNested, "NL80211_PMSR_TYPE_FTM"},
};
constexpr AttrRule kFtmCapaRules[] = {
    {NL80211_PMSR_FTM_CAPA_ATTR_ASAP, K::kFlag, "NL80211_PMSR_FTM_CAPA_ATTR_ASAP"},
    {NL80211_PMSR_FTM_CAPA_ATTR_NON_ASAP, K::kFlag, "NL80211_PMSR_FTM_CAPA_ATTR_NON_ASAP"},
    {NL80211_PMSR_FTM_CAPA_ATTR_REQ_LCI, K::kFlag, "NL80211_PMSR_FTM_CAPA_ATTR_REQ_LCI"},
    {NL80211_PMSR_FTM_CAPA_ATTR_REQ_CIVICLOC, K::kFlag, "NL80211_PMSR_FTM_CAPA_ATTR_REQ_CIVICLOC"},
    {NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES, K::kU32, "NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES", true},
    {NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS, K::kU32, "NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS", true},
    // The uapi text and iw say u8; the kernel sends u32 (nl80211_send_pmsr_ftm_capa).
    {NL80211_PMSR_FTM_CAPA_ATTR_MAX_BURSTS_EXPONENT, K::kU32,
     "NL80211_PMSR_FTM_CAPA_ATTR_MAX_BURSTS_EXPONENT"},
    {NL80211_PMSR_FTM_CAPA_ATTR_MAX_FTMS_PER_BURST, K::kU32,
     "NL80211_PMSR_FTM_CAPA_ATTR_MAX_FTMS_PER_BURST"},
    {NL80211_PMSR_FTM_CAPA_ATTR_TRIGGER_BASED, K::kFlag,
     "NL80211_PMSR_FTM_CAPA_ATTR_TRIGGER_BASED"},
    {NL80211_PMSR_FTM_CAPA_ATTR_NON_TRIGGER_BASED, K::kFlag,
     "NL80211_PMSR_FTM_CAPA_ATTR_NON_TRIGGER_BASED"},
};

constexpr AttrRule kInterfaceRules[] = {
    {NL80211_ATTR_IFINDEX, K::kU32, "NL80211_ATTR_IFINDEX", true},
    {NL80211_ATTR_IFNAME, K::kString, "NL80211_ATTR_IFNAME", false, false, 16},
    {NL80211_ATTR_WIPHY, K::kU32, "NL80211_ATTR_WIPHY", true},
    {NL80211_ATTR_WDEV, K::kU64, "NL80211_ATTR_WDEV"},
    {NL80211_ATTR_MAC, K::kMac, "NL80211_ATTR_MAC"},
    {NL80211_ATTR_IFTYPE, K::kU32, "NL80211_ATTR_IFTYPE"},
};

constexpr AttrRule kScanMessageRules[] = {
    {NL80211_ATTR_IFINDEX, K::kU32, "NL80211_ATTR_IFINDEX"},
    {NL80211_ATTR_WDEV, K::kU64, "NL80211_ATTR_WDEV"},
    {NL80211_ATTR_GENERATION, K::kU32, "NL80211_ATTR_GENERATION"},
    {NL80211_ATTR_BSS, K::kNested, "NL80211_ATTR_BSS", true},
};
constexpr AttrRule kBssRules[] = {
    {NL80211_BSS_BSSID, K::kMac, "NL80211_BSS_BSSID", true},
    {NL80211_BSS_FREQUENCY, K::kU32, "NL80211_BSS_FREQUENCY", true},
    {NL80211_BSS_TSF, K::kU64, "NL80211_BSS_TSF"},
    {NL80211_BSS_BEACON_INTERVAL, K::kU16, "NL80211_BSS_BEACON_INTERVAL"},
    {NL80211_BSS_CAPABILITY, K::kU16, "NL80211_BSS_CAPABILITY"},
    {NL80211_BSS_INFORMATION_ELEMENTS, K::kBinary, "NL80211_BSS_INFORMATION_ELEMENTS"},
    {NL80211_BSS_SIGNAL_MBM, K::kS32, "NL80211_BSS_SIGNAL_MBM"},
    {NL80211_BSS_SIGNAL_UNSPEC, K::kU8, "NL80211_BSS_SIGNAL_UNSPEC"},
    {NL80211_BSS_STATUS, K::kU32, "NL80211_BSS_STATUS"},
    {NL80211_BSS_SEEN_MS_AGO, K::kU32, "NL80211_BSS_SEEN_MS_AGO"},
    {NL80211_BSS_BEACON_IES, K::kBinary, "NL80211_BSS_BEACON_IES"},
    {NL80211_BSS_CHAN_WIDTH, K::kU32, "NL80211_BSS_CHAN_WIDTH"},
    {NL80211_BSS_BEACON_TSF, K::kU64, "NL80211_BSS_BEACON_TSF"},
    {NL80211_BSS_PRESP_DATA, K::kFlag, "NL80211_BSS_PRESP_DATA"},
    {NL80211_BSS_LAST_SEEN_BOOTTIME, K::kU64, "NL80211_BSS_LAST_SEEN_BOOTTIME"},
    {NL80211_BSS_FREQUENCY_OFFSET, K::kU32, "NL80211_BSS_FREQUENCY_OFFSET"},
};

constexpr AttrRule kScanNoticeRules[] = {
    {NL80211_ATTR_WIPHY, K::kU32, "NL80211_ATTR_WIPHY"},
    {NL80211_ATTR_IFINDEX, K::kU32, "NL80211_ATTR_IFINDEX"},
    {NL80211_ATTR_WDEV, K::kU64, "NL80211_ATTR_WDEV"},
};

constexpr AttrRule kPmsrResultRules[] = {
    {NL80211_ATTR_WIPHY, K::kU32, "NL80211_ATTR_WIPHY"},
    {NL80211_ATTR_WDEV, K::kU64, "NL80211_ATTR_WDEV"},
    {NL80211_ATTR_COOKIE, K::kU64, "NL80211_ATTR_COOKIE", true},
    {NL80211_ATTR_PEER_MEASUREMENTS, K::kNested, "NL80211_ATTR_PEER_MEASUREMENTS"},
};
constexpr AttrRule kPmsrResultOuterRules[] = {
    {NL80211_PMSR_ATTR_PEERS, K::kNested, "NL80211_PMSR_ATTR_PEERS", true},
};
constexpr AttrRule kPeerResultRules[] = {
    {NL80211_PMSR_PEER_ATTR_ADDR, K::kMac, "NL80211_PMSR_PEER_ATTR_ADDR", true},
    {NL80211_PMSR_PEER_ATTR_RESP, K::kNested, "NL80211_PMSR_PEER_ATTR_RESP", true},
};
constexpr AttrRule kRespRules[] = {
    {NL80211_PMSR_RESP_ATTR_STATUS, K::kU32, "NL80211_PMSR_RESP_ATTR_STATUS", true},
    {NL80211_PMSR_RESP_ATTR_HOST_TIME, K::kU64, "NL80211_PMSR_RESP_ATTR_HOST_TIME"},
    {NL80211_PMSR_RESP_ATTR_AP_TSF, K::kU64, "NL80211_PMSR_RESP_ATTR_AP_TSF"},
    {NL80211_PMSR_RESP_ATTR_FINAL, K::kFlag, "NL80211_PMSR_RESP_ATTR_FINAL"},
    {NL80211_PMSR_RESP_ATTR_DATA, K::kNested, "NL80211_PMSR_RESP_ATTR_DATA"},
};
constexpr AttrRule kRespDataRules[] = {
    {NL80211_PMSR_TYPE_FTM, K::kNested, "NL80211_PMSR_TYPE_FTM"},
};
constexpr AttrRule kFtmRespRules[] = {
    {NL80211_PMSR_FTM_RESP_ATTR_FAIL_REASON, K::kU32, "NL80211_PMSR_FTM_RESP_ATTR_FAIL_REASON"},
    {NL80211_PMSR_FTM_RESP_ATTR_BURST_INDEX, K::kU32, "NL80211_PMSR_FTM_RESP_ATTR_BURST_INDEX"},
    {NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_ATTEMPTS, K::kU32,
     "NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_ATTEMPTS"},
    {NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_SUCCESSES, K::kU32,
     "NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_SUCCESSES"},
    {NL80211_PMSR_FTM_RESP_ATTR_BUSY_RETRY_TIME, K::kU32,
     "NL80211_PMSR_FTM_RESP_ATTR_BUSY_RETRY_TIME"},
    {NL80211_PMSR_FTM_RESP_ATTR_NUM_BURSTS_EXP, K::kU8,
     "NL80211_PMSR_FTM_RESP_ATTR_NUM_BURSTS_EXP"},
    {NL80211_PMSR_FTM_RESP_ATTR_BURST_DURATION, K::kU8,
     "NL80211_PMSR_FTM_RESP_ATTR_BURST_DURATION"},
    {NL80211_PMSR_FTM_RESP_ATTR_FTMS_PER_BURST, K::kU8,
     "NL80211_PMSR_FTM_RESP_ATTR_FTMS_PER_BURST"},
    {NL80211_PMSR_FTM_RESP_ATTR_RSSI_AVG, K::kS32, "NL80211_PMSR_FTM_RESP_ATTR_RSSI_AVG"},
    {NL80211_PMSR_FTM_RESP_ATTR_RSSI_SPREAD, K::kS32, "NL80211_PMSR_FTM_RESP_ATTR_RSSI_SPREAD"},
    {NL80211_PMSR_FTM_RESP_ATTR_RTT_AVG, K::kS64, "NL80211_PMSR_FTM_RESP_ATTR_RTT_AVG"},
    {NL80211_PMSR_FTM_RESP_ATTR_RTT_VARIANCE, K::kU64, "NL80211_PMSR_FTM_RESP_ATTR_RTT_VARIANCE"},
    {NL80211_PMSR_FTM_RESP_ATTR_RTT_SPREAD, K::kU64, "NL80211_PMSR_FTM_RESP_ATTR_RTT_SPREAD"},
    {NL80211_PMSR_FTM_RESP_ATTR_DIST_AVG, K::kS64, "NL80211_PMSR_FTM_RESP_ATTR_DIST_AVG"},
    {NL80211_PMSR_FTM_RESP_ATTR_DIST_VARIANCE, K::kU64, "NL80211_PMSR_FTM_RESP_ATTR_DIST_VARIANCE"},
    {NL80211_PMSR_FTM_RESP_ATTR_DIST_SPREAD, K::kU64, "NL80211_PMSR_FTM_RESP_ATTR_DIST_SPREAD"},
    {NL80211_PMSR_FTM_RESP_ATTR_LCI, K::kBinary, "NL80211_PMSR_FTM_RESP_ATTR_LCI", false, false,
     256},
    {NL80211_PMSR_FTM_RESP_ATTR_CIVICLOC, K::kBinary, "NL80211_PMSR_FTM_RESP_ATTR_CIVICLOC", false,
     false, 256},
};

constexpr AttrRule kPmsrCompleteRules[] = {
    {NL80211_ATTR_WIPHY, K::kU32, "NL80211_ATTR_WIPHY"},
    {NL80211_ATTR_WDEV, K::kU64, "NL80211_ATTR_WDEV"},
    {NL80211_ATTR_COOKIE, K::kU64, "NL80211_ATTR_COOKIE", true},
};

// Request side (what the kernel's policies accept), used to read requests back.
constexpr AttrRule kPeerMeasurementsRules[] = {
    {NL80211_ATTR_TIMEOUT, K::kU32, "NL80211_ATTR_TIMEOUT"},
    {NL80211_PMSR_ATTR_PEERS, K::kNested, "NL80211_PMSR_ATTR_PEERS", true, true},
};
constexpr AttrRule kPeerRequestRules[] = {
    {NL80211_PMSR_PEER_ATTR_ADDR, K::kMac, "NL80211_PMSR_PEER_ATTR_ADDR", true},
    {NL80211_PMSR_PEER_ATTR_CHAN, K::kNested, "NL80211_PMSR_PEER_ATTR_CHAN", true},
    {NL80211_PMSR_PEER_ATTR_REQ, K::kNested, "NL80211_PMSR_PEER_ATTR_REQ", true},
};
constexpr AttrRule kChanRules[] = {
    {NL80211_ATTR_WIPHY_FREQ, K::kU32, "NL80211_ATTR_WIPHY_FREQ", true},
    {NL80211_ATTR_CHANNEL_WIDTH, K::kU32, "NL80211_ATTR_CHANNEL_WIDTH"},
    {NL80211_ATTR_CENTER_FREQ1, K::kU32, "NL80211_ATTR_CENTER_FREQ1"},
    {NL80211_ATTR_CENTER_FREQ2, K::kU32, "NL80211_ATTR_CENTER_FREQ2"},
};
constexpr AttrRule kReqRules[] = {
    {NL80211_PMSR_REQ_ATTR_DATA, K::kNested, "NL80211_PMSR_REQ_ATTR_DATA", true},
    {NL80211_PMSR_REQ_ATTR_GET_AP_TSF, K::kFlag, "NL80211_PMSR_REQ_ATTR_GET_AP_TSF"},
};
constexpr AttrRule kFtmReqRules[] = {
    {NL80211_PMSR_FTM_REQ_ATTR_ASAP, K::kFlag, "NL80211_PMSR_FTM_REQ_ATTR_ASAP"},
    {NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE, K::kU32, "NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE"},
    {NL80211_PMSR_FTM_REQ_ATTR_NUM_BURSTS_EXP, K::kU8, "NL80211_PMSR_FTM_REQ_ATTR_NUM_BURSTS_EXP"},
    {NL80211_PMSR_FTM_REQ_ATTR_BURST_PERIOD, K::kU16, "NL80211_PMSR_FTM_REQ_ATTR_BURST_PERIOD"},
    {NL80211_PMSR_FTM_REQ_ATTR_BURST_DURATION, K::kU8, "NL80211_PMSR_FTM_REQ_ATTR_BURST_DURATION"},
    {NL80211_PMSR_FTM_REQ_ATTR_FTMS_PER_BURST, K::kU8, "NL80211_PMSR_FTM_REQ_ATTR_FTMS_PER_BURST"},
    {NL80211_PMSR_FTM_REQ_ATTR_NUM_FTMR_RETRIES, K::kU8,
     "NL80211_PMSR_FTM_REQ_ATTR_NUM_FTMR_RETRIES"},
    {NL80211_PMSR_FTM_REQ_ATTR_REQUEST_LCI, K::kFlag, "NL80211_PMSR_FTM_REQ_ATTR_REQUEST_LCI"},
    {NL80211_PMSR_FTM_REQ_ATTR_REQUEST_CIVICLOC, K::kFlag,
     "NL80211_PMSR_FTM_REQ_ATTR_REQUEST_CIVICLOC"},
    {NL80211_PMSR_FTM_REQ_ATTR_TRIGGER_BASED, K::kFlag, "NL80211_PMSR_FTM_REQ_ATTR_TRIGGER_BASED"},
    {NL80211_PMSR_FTM_REQ_ATTR_NON_TRIGGER_BASED, K::kFlag,
     "NL80211_PMSR_FTM_REQ_ATTR_NON_TRIGGER_BASED"},
};

core::Result<void> CheckCmd(const GenlMessage& message, std::initializer_list<uint8_t> cmds,
                            const char* what) {
  if (std::find(cmds.begin(), cmds.end(), message.cmd) == cmds.end()) {
    return MakeError(ErrorCode::kParse,
                     std::string(what) + ": unexpected command " + CommandName(message.cmd));
  }
  return core::Ok();
}

// The operating channel from HT / VHT / HE Operation (IEEE 802.11-2020 9.4.2.56, .158, .249).
void ApplyOperation(IeInfo& info, int primary_mhz, ByteView ht_op, ByteView vht_op,
                    ByteView he_6g_op) {
  if (!ht_op.empty()) {
    info.width = ChanWidth::k20;
    const int secondary = ht_op[1] & 0x3;  // 1: above, 3: below
    const bool any_width = ht_op[1] & 0x4;
    if (any_width && (secondary == 1 || secondary == 3)) {
      info.width = ChanWidth::k40;
      info.center_freq1_mhz = primary_mhz + (secondary == 1 ? 10 : -10);
    }
  }
  auto apply_vht = [&](uint8_t width, uint8_t seg0, uint8_t seg1) {
    if (width == 0 || seg0 == 0) return;
    const int cf0 = ChannelToFreqMhz(seg0, primary_mhz);
    const int cf1 = seg1 ? ChannelToFreqMhz(seg1, primary_mhz) : 0;
    if (width == 1) {
      if (seg1 == 0) {
        info.width = ChanWidth::k80;
        info.center_freq1_mhz = cf0;
      } else if (std::abs(seg1 - seg0) == 8) {
        info.width = ChanWidth::k160;
        info.center_freq1_mhz = cf1;
      } else if (std::abs(seg1 - seg0) > 16) {
        info.width = ChanWidth::k80P80;
        info.center_freq1_mhz = cf0;
        info.center_freq2_mhz = cf1;
      }
    } else if (width == 2) {  // deprecated 160 MHz signalling
      info.width = ChanWidth::k160;
      info.center_freq1_mhz = cf0;
    } else if (width == 3) {  // deprecated 80+80 signalling
      info.width = ChanWidth::k80P80;
      info.center_freq1_mhz = cf0;
      info.center_freq2_mhz = cf1;
    }
  };
  if (vht_op.size() >= 3 && info.width == ChanWidth::k40)
    apply_vht(vht_op[0], vht_op[1], vht_op[2]);
  if (he_6g_op.size() >= 5) {
    const int width = he_6g_op[1] & 0x3;
    const int cf0 = ChannelToFreqMhz(he_6g_op[2], primary_mhz);
    const int cf1 = he_6g_op[3] ? ChannelToFreqMhz(he_6g_op[3], primary_mhz) : 0;
    if (width == 0) {
      info.width = ChanWidth::k20;
      info.center_freq1_mhz = 0;
    } else if (width == 1) {
      info.width = ChanWidth::k40;
      info.center_freq1_mhz = cf0;
    } else if (width == 2) {
      info.width = ChanWidth::k80;
      info.center_freq1_mhz = cf0;
    } else if (cf1 != 0 && std::abs(cf1 - cf0) == 40) {
      info.width = ChanWidth::k160;
      info.center_freq1_mhz = cf1;
    } else if (cf1 != 0) {
      info.width = ChanWidth::k80P80;
      info.center_freq1_mhz = cf0;
      info.center_freq2_mhz = cf1;
    }
  }
}

core::Result<FtmPeerRequest> ParsePeerRequestItem(ByteView peer, std::string_view where) {
  RTTLOC_ASSIGN_OR_RETURN(auto attrs, AttrSet::Parse(peer, kPeerRequestRules, where));
  FtmPeerRequest out;
  out.addr = attrs.Mac(NL80211_PMSR_PEER_ATTR_ADDR);
  RTTLOC_ASSIGN_OR_RETURN(auto chan,
                          AttrSet::Parse(attrs.Bytes(NL80211_PMSR_PEER_ATTR_CHAN), kChanRules,
                                         std::string(where) + " NL80211_PMSR_PEER_ATTR_CHAN"));
  out.freq_mhz = static_cast<int>(chan.U32(NL80211_ATTR_WIPHY_FREQ));
  if (chan.Has(NL80211_ATTR_CHANNEL_WIDTH)) {
    RTTLOC_ASSIGN_OR_RETURN(out.width, ToChanWidth(chan.U32(NL80211_ATTR_CHANNEL_WIDTH), where));
  }
  if (chan.Has(NL80211_ATTR_CENTER_FREQ1))
    out.center_freq1_mhz = static_cast<int>(chan.U32(NL80211_ATTR_CENTER_FREQ1));
  if (chan.Has(NL80211_ATTR_CENTER_FREQ2))
    out.center_freq2_mhz = static_cast<int>(chan.U32(NL80211_ATTR_CENTER_FREQ2));
  RTTLOC_ASSIGN_OR_RETURN(auto req,
                          AttrSet::Parse(attrs.Bytes(NL80211_PMSR_PEER_ATTR_REQ), kReqRules,
                                         std::string(where) + " NL80211_PMSR_PEER_ATTR_REQ"));
  out.get_ap_tsf = req.Has(NL80211_PMSR_REQ_ATTR_GET_AP_TSF);
  RTTLOC_ASSIGN_OR_RETURN(auto data,
                          AttrSet::Parse(req.Bytes(NL80211_PMSR_REQ_ATTR_DATA), kRespDataRules,
                                         std::string(where) + " NL80211_PMSR_REQ_ATTR_DATA"));
  if (!data.Has(NL80211_PMSR_TYPE_FTM)) {
    return MakeError(ErrorCode::kParse,
                     std::string(where) + ": no FTM request in NL80211_PMSR_REQ_ATTR_DATA");
  }
  RTTLOC_ASSIGN_OR_RETURN(auto ftm, AttrSet::Parse(data.Bytes(NL80211_PMSR_TYPE_FTM), kFtmReqRules,
                                                   std::string(where) + " NL80211_PMSR_TYPE_FTM"));
  out.asap = ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_ASAP);
  if (ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE)) {
    const uint32_t p = ftm.U32(NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE);
    if (p > 4)
      return MakeError(ErrorCode::kParse,
                       std::string(where) + ": unknown preamble " + std::to_string(p));
    out.preamble = static_cast<Preamble>(p);
  }
  if (ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_NUM_BURSTS_EXP))
    out.num_bursts_exp = ftm.U8(NL80211_PMSR_FTM_REQ_ATTR_NUM_BURSTS_EXP);
  if (ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_BURST_PERIOD))
    out.burst_period_100ms = ftm.U16(NL80211_PMSR_FTM_REQ_ATTR_BURST_PERIOD);
  if (ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_BURST_DURATION))
    out.burst_duration = ftm.U8(NL80211_PMSR_FTM_REQ_ATTR_BURST_DURATION);
  if (ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_FTMS_PER_BURST))
    out.ftms_per_burst = ftm.U8(NL80211_PMSR_FTM_REQ_ATTR_FTMS_PER_BURST);
  if (ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_NUM_FTMR_RETRIES))
    out.ftmr_retries = ftm.U8(NL80211_PMSR_FTM_REQ_ATTR_NUM_FTMR_RETRIES);
  out.request_lci = ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_REQUEST_LCI);
  out.request_civic = ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_REQUEST_CIVICLOC);
  out.trigger_based = ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_TRIGGER_BASED);
  out.non_trigger_based = ftm.Has(NL80211_PMSR_FTM_REQ_ATTR_NON_TRIGGER_BASED);
  return out;
}

}  // namespace

int ChanWidthMhz(ChanWidth width) {
  switch (width) {
    case ChanWidth::k20NoHt:
    case ChanWidth::k20:
      return 20;
    case ChanWidth::k40:
      return 40;
    case ChanWidth::k80:
      return 80;
    case ChanWidth::k80P80:
    case ChanWidth::k160:
      return 160;
    case ChanWidth::k5:
      return 5;
    case ChanWidth::k10:
      return 10;
    case ChanWidth::k320:
      return 320;
  }
  return 20;
}

const char* ChanWidthName(ChanWidth width) {
  switch (width) {
    case ChanWidth::k20NoHt:
      return "20-noht";
    case ChanWidth::k20:
      return "20";
    case ChanWidth::k40:
      return "40";
    case ChanWidth::k80:
      return "80";
    case ChanWidth::k80P80:
      return "80+80";
    case ChanWidth::k160:
      return "160";
    case ChanWidth::k5:
      return "5";
    case ChanWidth::k10:
      return "10";
    case ChanWidth::k320:
      return "320";
  }
  return "?";
}

const char* PreambleName(Preamble preamble) {
  switch (preamble) {
    case Preamble::kLegacy:
      return "legacy";
    case Preamble::kHt:
      return "ht";
    case Preamble::kVht:
      return "vht";
    case Preamble::kDmg:
      return "dmg";
    case Preamble::kHe:
      return "he";
  }
  return "?";
}

std::vector<std::string> FtmCapabilities::BandwidthNames() const {
  std::vector<std::string> names;
  for (ChanWidth w :
       {ChanWidth::k20NoHt, ChanWidth::k20, ChanWidth::k40, ChanWidth::k80, ChanWidth::k80P80,
        ChanWidth::k160, ChanWidth::k320, ChanWidth::k5, ChanWidth::k10}) {
    if (HasBandwidth(w)) names.push_back(ChanWidthName(w));
  }
  return names;
}

bool WiphyInfo::HasExtFeature(unsigned bit) const {
  return bit / 8 < ext_features.size() && (ext_features[bit / 8] >> (bit % 8)) & 1;
}

core::Result<FtmCapabilities> ParsePmsrCapabilities(ByteView nest) {
  RTTLOC_ASSIGN_OR_RETURN(auto pmsr,
                          AttrSet::Parse(nest, kPmsrCapaRules, "NL80211_ATTR_PEER_MEASUREMENTS"));
  FtmCapabilities caps;
  caps.max_peers = pmsr.U32(NL80211_PMSR_ATTR_MAX_PEERS);
  caps.report_ap_tsf = pmsr.Has(NL80211_PMSR_ATTR_REPORT_AP_TSF);
  caps.randomize_mac = pmsr.Has(NL80211_PMSR_ATTR_RANDOMIZE_MAC_ADDR);
  if (!pmsr.Has(NL80211_PMSR_ATTR_TYPE_CAPA)) {
    return MakeError(ErrorCode::kUnsupported,
                     "peer measurement without NL80211_PMSR_ATTR_TYPE_CAPA");
  }
  RTTLOC_ASSIGN_OR_RETURN(auto types,
                          AttrSet::Parse(pmsr.Bytes(NL80211_PMSR_ATTR_TYPE_CAPA), kTypeCapaRules,
                                         "NL80211_PMSR_ATTR_TYPE_CAPA"));
  if (!types.Has(NL80211_PMSR_TYPE_FTM)) {
    return MakeError(ErrorCode::kUnsupported, "peer measurement without the FTM type");
  }
  RTTLOC_ASSIGN_OR_RETURN(auto ftm,
                          AttrSet::Parse(types.Bytes(NL80211_PMSR_TYPE_FTM), kFtmCapaRules,
                                         "NL80211_PMSR_TYPE_FTM capability"));
  caps.asap = ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_ASAP);
  caps.non_asap = ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_NON_ASAP);
  caps.request_lci = ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_REQ_LCI);
  caps.request_civic = ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_REQ_CIVICLOC);
  caps.trigger_based = ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_TRIGGER_BASED);
  caps.non_trigger_based = ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_NON_TRIGGER_BASED);
  caps.preambles = ftm.U32(NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES);
  caps.bandwidths = ftm.U32(NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS);
  if (ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_MAX_BURSTS_EXPONENT)) {
    caps.max_bursts_exponent = ftm.U32(NL80211_PMSR_FTM_CAPA_ATTR_MAX_BURSTS_EXPONENT);
  }
  if (ftm.Has(NL80211_PMSR_FTM_CAPA_ATTR_MAX_FTMS_PER_BURST)) {
    caps.max_ftms_per_burst = ftm.U32(NL80211_PMSR_FTM_CAPA_ATTR_MAX_FTMS_PER_BURST);
  }
  return caps;
}

core::Result<void> MergeWiphyMessage(const GenlMessage& message,
                                     std::map<uint32_t, WiphyInfo>& wiphys) {
  RTTLOC_RETURN_IF_ERROR(CheckCmd(message, {NL80211_CMD_NEW_WIPHY}, "wiphy dump"));
  RTTLOC_ASSIGN_OR_RETURN(auto attrs,
                          AttrSet::Parse(message.attrs, kWiphyRules, Where("wiphy", message.cmd)));
  const uint32_t index = attrs.U32(NL80211_ATTR_WIPHY);
  WiphyInfo& wiphy = wiphys[index];
  wiphy.index = index;
  if (attrs.Has(NL80211_ATTR_WIPHY_NAME))
    wiphy.name = EscapeText(attrs.String(NL80211_ATTR_WIPHY_NAME));
  if (attrs.Has(NL80211_ATTR_EXT_FEATURES)) {
    ByteView raw = attrs.Bytes(NL80211_ATTR_EXT_FEATURES);
    wiphy.ext_features.assign(raw.begin(), raw.end());
  }
  if (attrs.Has(NL80211_ATTR_PEER_MEASUREMENTS)) {
    wiphy.pmsr = true;
    auto caps = ParsePmsrCapabilities(attrs.Bytes(NL80211_ATTR_PEER_MEASUREMENTS));
    if (caps) {
      wiphy.ftm = *caps;
    } else if (caps.error().code != ErrorCode::kUnsupported) {
      return Wrap(caps.error(), "wiphy " + std::to_string(index));
    }
  }
  return core::Ok();
}

core::Result<InterfaceInfo> ParseInterface(const GenlMessage& message) {
  RTTLOC_RETURN_IF_ERROR(CheckCmd(
      message, {NL80211_CMD_NEW_INTERFACE, NL80211_CMD_DEL_INTERFACE, NL80211_CMD_SET_INTERFACE},
      "interface"));
  RTTLOC_ASSIGN_OR_RETURN(
      auto attrs, AttrSet::Parse(message.attrs, kInterfaceRules, Where("interface", message.cmd)));
  InterfaceInfo info;
  info.ifindex = attrs.U32(NL80211_ATTR_IFINDEX);
  info.kernel_name = attrs.String(NL80211_ATTR_IFNAME);
  info.name = EscapeText(info.kernel_name);
  info.wiphy = attrs.U32(NL80211_ATTR_WIPHY);
  if (attrs.Has(NL80211_ATTR_WDEV)) info.wdev = attrs.U64(NL80211_ATTR_WDEV);
  if (attrs.Has(NL80211_ATTR_MAC)) info.address = attrs.Mac(NL80211_ATTR_MAC);
  if (attrs.Has(NL80211_ATTR_IFTYPE)) info.iftype = attrs.U32(NL80211_ATTR_IFTYPE);
  return info;
}

int ChannelToFreqMhz(int channel, int primary_mhz) {
  if (primary_mhz < 3000) return channel == 14 ? 2484 : 2407 + 5 * channel;
  if (primary_mhz >= 5925 && primary_mhz < 7200) return channel == 2 ? 5935 : 5950 + 5 * channel;
  if (primary_mhz >= 58000) return 56160 + 2160 * channel;
  return 5000 + 5 * channel;
}

std::string EscapeText(std::string_view bytes) {
  // The length of the well-formed UTF-8 sequence at `at` (RFC 3629 section 4: no overlong forms,
  // no surrogates, nothing above U+10FFFF), or 0.
  auto sequence = [&](size_t at) -> size_t {
    const auto byte = [&](size_t i) { return static_cast<uint8_t>(bytes[i]); };
    const uint8_t lead = byte(at);
    size_t length = 0;
    uint8_t low = 0x80, high = 0xbf;  // the second byte's range
    if (lead >= 0xc2 && lead <= 0xdf) {
      length = 2;
    } else if (lead >= 0xe0 && lead <= 0xef) {
      length = 3;
      if (lead == 0xe0) low = 0xa0;
      if (lead == 0xed) high = 0x9f;
    } else if (lead >= 0xf0 && lead <= 0xf4) {
      length = 4;
      if (lead == 0xf0) low = 0x90;
      if (lead == 0xf4) high = 0x8f;
    } else {
      return 0;
    }
    if (bytes.size() - at < length) return 0;
    if (byte(at + 1) < low || byte(at + 1) > high) return 0;
    for (size_t i = 2; i < length; ++i) {
      if (byte(at + i) < 0x80 || byte(at + i) > 0xbf) return 0;
    }
    return length;
  };
  std::string text;
  for (size_t at = 0; at < bytes.size();) {
    const auto c = static_cast<uint8_t>(bytes[at]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      text += static_cast<char>(c);
      ++at;
    } else if (const size_t length = c >= 0x80 ? sequence(at) : 0; length > 0) {
      text.append(bytes.substr(at, length));
      at += length;
    } else {
      char escaped[5];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", c);
      text += escaped;
      ++at;
    }
  }
  return text;
}

core::Result<IeInfo> ParseIes(ByteView ies, int primary_mhz) {
  IeInfo info;
  ByteView ht_op, vht_op, he_6g_op;
  size_t offset = 0;
  bool have_ssid = false;
  while (offset < ies.size()) {
    if (ies.size() - offset < 2) {
      return MakeError(ErrorCode::kParse,
                       "IEs: truncated element header at offset " + std::to_string(offset));
    }
    const uint8_t id = ies[offset];
    const size_t len = ies[offset + 1];
    if (ies.size() - offset - 2 < len) {
      return MakeError(ErrorCode::kParse, "IEs: element " + std::to_string(id) + " at offset " +
                                              std::to_string(offset) + " is truncated (length " +
                                              std::to_string(len) + ")");
    }
    ByteView body = ies.subspan(offset + 2, len);
    offset += 2 + len;
    switch (id) {
      case 0:  // SSID; the first one counts (a probe response repeats nothing)
        if (!have_ssid) {
          info.ssid = EscapeText({reinterpret_cast<const char*>(body.data()), body.size()});
        }
        have_ssid = true;
        break;
      case 61:  // HT Operation
        if (len >= 22) ht_op = body;
        info.ht = true;
        break;
      case 192:  // VHT Operation
        if (len >= 5) vht_op = body;
        info.vht = true;
        break;
      case 70:  // RM Enabled Capabilities
        if (len == 5) {
          std::array<uint8_t, 5> caps{};
          std::copy(body.begin(), body.end(), caps.begin());
          info.rm_capabilities = caps;
          info.ftm_range_report = caps[4] & 0x04;  // bit 34
        }
        break;
      case 127:  // Extended Capabilities
        if (len > 8) {
          info.ftm_responder = body[8] & 0x40;  // bit 70
          info.ftm_initiator = body[8] & 0x80;  // bit 71
        }
        break;
      case 255:                           // Element ID Extension
        if (len >= 1 && body[0] == 36) {  // HE Operation
          info.he = true;
          if (len >= 7) {
            const uint32_t params = body[1] | (body[2] << 8) | (body[3] << 16);
            size_t at = 7;  // ext id, params (3), BSS color (1), basic HE-MCS (2)
            if (params & (1u << 14)) at += 3;  // VHT Operation Information
            if (params & (1u << 15)) at += 1;  // Max Co-Hosted BSSID Indicator
            if ((params & (1u << 17)) && len >= at + 5) he_6g_op = body.subspan(at, 5);
          }
        }
        break;
      default:
        break;
    }
  }
  ApplyOperation(info, primary_mhz, ht_op, vht_op, he_6g_op);
  return info;
}

core::Result<BssInfo> ParseScanResult(const GenlMessage& message) {
  RTTLOC_RETURN_IF_ERROR(CheckCmd(message, {NL80211_CMD_NEW_SCAN_RESULTS}, "scan result"));
  const std::string where = Where("scan result", message.cmd);
  RTTLOC_ASSIGN_OR_RETURN(auto top, AttrSet::Parse(message.attrs, kScanMessageRules, where));
  RTTLOC_ASSIGN_OR_RETURN(auto bss, AttrSet::Parse(top.Bytes(NL80211_ATTR_BSS), kBssRules,
                                                   where + " NL80211_ATTR_BSS"));
  BssInfo info;
  if (top.Has(NL80211_ATTR_IFINDEX)) info.ifindex = top.U32(NL80211_ATTR_IFINDEX);
  info.bss.bssid = bss.Mac(NL80211_BSS_BSSID);
  info.bss.freq_mhz = static_cast<int>(bss.U32(NL80211_BSS_FREQUENCY));
  if (bss.Has(NL80211_BSS_SIGNAL_MBM)) {
    info.bss.signal_dbm = bss.S32(NL80211_BSS_SIGNAL_MBM) / 100.0;
    info.has_signal = true;
  }
  if (bss.Has(NL80211_BSS_LAST_SEEN_BOOTTIME))
    info.last_seen_boottime_ns = bss.U64(NL80211_BSS_LAST_SEEN_BOOTTIME);
  if (bss.Has(NL80211_BSS_SEEN_MS_AGO)) info.seen_ms_ago = bss.U32(NL80211_BSS_SEEN_MS_AGO);
  ByteView ies = bss.Has(NL80211_BSS_INFORMATION_ELEMENTS)
                     ? bss.Bytes(NL80211_BSS_INFORMATION_ELEMENTS)
                     : bss.Bytes(NL80211_BSS_BEACON_IES);
  auto parsed = ParseIes(ies, info.bss.freq_mhz);
  if (!parsed) return Wrap(parsed.error(), where + " " + info.bss.bssid.ToString());
  info.bss.ssid = parsed->ssid;
  info.bss.ftm_responder = parsed->ftm_responder;
  info.width = parsed->width;
  info.center_freq1_mhz = parsed->center_freq1_mhz;
  info.center_freq2_mhz = parsed->center_freq2_mhz;
  info.bss.bw_mhz = ChanWidthMhz(parsed->width);
  info.ht = parsed->ht;
  info.vht = parsed->vht;
  info.he = parsed->he;
  info.ftm_range_report = parsed->ftm_range_report;
  return info;
}

core::Result<ScanNotice> ParseScanNotice(const GenlMessage& message) {
  RTTLOC_RETURN_IF_ERROR(CheckCmd(
      message, {NL80211_CMD_TRIGGER_SCAN, NL80211_CMD_NEW_SCAN_RESULTS, NL80211_CMD_SCAN_ABORTED},
      "scan event"));
  RTTLOC_ASSIGN_OR_RETURN(
      auto attrs, AttrSet::Parse(message.attrs, kScanNoticeRules, Where("event", message.cmd)));
  ScanNotice notice;
  notice.cmd = message.cmd;
  if (attrs.Has(NL80211_ATTR_IFINDEX)) notice.ifindex = attrs.U32(NL80211_ATTR_IFINDEX);
  if (attrs.Has(NL80211_ATTR_WIPHY)) notice.wiphy = attrs.U32(NL80211_ATTR_WIPHY);
  if (attrs.Has(NL80211_ATTR_WDEV)) notice.wdev = attrs.U64(NL80211_ATTR_WDEV);
  return notice;
}

core::Result<std::vector<PmsrPeerResult>> ParsePmsrPeers(ByteView peers_nest) {
  RTTLOC_ASSIGN_OR_RETURN(auto items, ArrayItems(peers_nest, "NL80211_PMSR_ATTR_PEERS"));
  std::vector<PmsrPeerResult> out;
  for (ByteView item : items) {
    RTTLOC_ASSIGN_OR_RETURN(auto peer, AttrSet::Parse(item, kPeerResultRules, "PMSR peer"));
    PmsrPeerResult result;
    result.addr = peer.Mac(NL80211_PMSR_PEER_ATTR_ADDR);
    const std::string where = "PMSR peer " + result.addr.ToString();
    RTTLOC_ASSIGN_OR_RETURN(auto resp,
                            AttrSet::Parse(peer.Bytes(NL80211_PMSR_PEER_ATTR_RESP), kRespRules,
                                           where + " NL80211_PMSR_PEER_ATTR_RESP"));
    result.status = resp.U32(NL80211_PMSR_RESP_ATTR_STATUS);
    if (resp.Has(NL80211_PMSR_RESP_ATTR_HOST_TIME))
      result.host_time_ns = resp.U64(NL80211_PMSR_RESP_ATTR_HOST_TIME);
    if (resp.Has(NL80211_PMSR_RESP_ATTR_AP_TSF))
      result.ap_tsf_us = resp.U64(NL80211_PMSR_RESP_ATTR_AP_TSF);
    result.final = resp.Has(NL80211_PMSR_RESP_ATTR_FINAL);
    if (resp.Has(NL80211_PMSR_RESP_ATTR_DATA)) {
      RTTLOC_ASSIGN_OR_RETURN(
          auto data, AttrSet::Parse(resp.Bytes(NL80211_PMSR_RESP_ATTR_DATA), kRespDataRules,
                                    where + " NL80211_PMSR_RESP_ATTR_DATA"));
      if (data.Has(NL80211_PMSR_TYPE_FTM)) {
        RTTLOC_ASSIGN_OR_RETURN(auto ftm, AttrSet::Parse(data.Bytes(NL80211_PMSR_TYPE_FTM),
                                                         kFtmRespRules, where + " FTM response"));
        result.has_ftm = true;
        auto u32 = [&](int type) -> std::optional<uint32_t> {
          if (!ftm.Has(static_cast<uint16_t>(type))) return std::nullopt;
          return ftm.U32(static_cast<uint16_t>(type));
        };
        auto u64 = [&](int type) -> std::optional<uint64_t> {
          if (!ftm.Has(static_cast<uint16_t>(type))) return std::nullopt;
          return ftm.U64(static_cast<uint16_t>(type));
        };
        result.fail_reason = u32(NL80211_PMSR_FTM_RESP_ATTR_FAIL_REASON);
        result.burst_index = u32(NL80211_PMSR_FTM_RESP_ATTR_BURST_INDEX);
        result.attempts = u32(NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_ATTEMPTS);
        result.successes = u32(NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_SUCCESSES);
        result.busy_retry_s = u32(NL80211_PMSR_FTM_RESP_ATTR_BUSY_RETRY_TIME);
        result.num_bursts_exp = ftm.U8(NL80211_PMSR_FTM_RESP_ATTR_NUM_BURSTS_EXP);
        result.burst_duration = ftm.U8(NL80211_PMSR_FTM_RESP_ATTR_BURST_DURATION);
        result.ftms_per_burst = ftm.U8(NL80211_PMSR_FTM_RESP_ATTR_FTMS_PER_BURST);
        if (auto v = u32(NL80211_PMSR_FTM_RESP_ATTR_RSSI_AVG))
          result.rssi_avg_half_dbm = static_cast<int32_t>(*v);
        if (auto v = u32(NL80211_PMSR_FTM_RESP_ATTR_RSSI_SPREAD))
          result.rssi_spread_half_dbm = static_cast<int32_t>(*v);
        if (auto v = u64(NL80211_PMSR_FTM_RESP_ATTR_RTT_AVG))
          result.rtt_avg_ps = static_cast<int64_t>(*v);
        result.rtt_variance_ps2 = u64(NL80211_PMSR_FTM_RESP_ATTR_RTT_VARIANCE);
        result.rtt_spread_ps = u64(NL80211_PMSR_FTM_RESP_ATTR_RTT_SPREAD);
        if (auto v = u64(NL80211_PMSR_FTM_RESP_ATTR_DIST_AVG))
          result.dist_avg_mm = static_cast<int64_t>(*v);
        result.dist_variance_mm2 = u64(NL80211_PMSR_FTM_RESP_ATTR_DIST_VARIANCE);
        result.dist_spread_mm = u64(NL80211_PMSR_FTM_RESP_ATTR_DIST_SPREAD);
        ByteView lci = ftm.Bytes(NL80211_PMSR_FTM_RESP_ATTR_LCI);
        result.lci.assign(lci.begin(), lci.end());
        ByteView civic = ftm.Bytes(NL80211_PMSR_FTM_RESP_ATTR_CIVICLOC);
        result.civic.assign(civic.begin(), civic.end());
      }
    }
    out.push_back(std::move(result));
  }
  return out;
}

core::Result<PmsrResultMessage> ParsePmsrResult(const GenlMessage& message) {
  RTTLOC_RETURN_IF_ERROR(CheckCmd(message, {NL80211_CMD_PEER_MEASUREMENT_RESULT}, "PMSR result"));
  RTTLOC_ASSIGN_OR_RETURN(
      auto attrs, AttrSet::Parse(message.attrs, kPmsrResultRules, "PEER_MEASUREMENT_RESULT"));
  PmsrResultMessage out;
  out.cookie = attrs.U64(NL80211_ATTR_COOKIE);
  if (attrs.Has(NL80211_ATTR_WIPHY)) out.wiphy = attrs.U32(NL80211_ATTR_WIPHY);
  if (attrs.Has(NL80211_ATTR_WDEV)) out.wdev = attrs.U64(NL80211_ATTR_WDEV);
  if (!attrs.Has(NL80211_ATTR_PEER_MEASUREMENTS)) {
    return MakeError(ErrorCode::kParse,
                     "PEER_MEASUREMENT_RESULT: missing attribute NL80211_ATTR_PEER_MEASUREMENTS");
  }
  RTTLOC_ASSIGN_OR_RETURN(
      auto outer, AttrSet::Parse(attrs.Bytes(NL80211_ATTR_PEER_MEASUREMENTS), kPmsrResultOuterRules,
                                 "PEER_MEASUREMENT_RESULT peers"));
  RTTLOC_ASSIGN_OR_RETURN(out.peers, ParsePmsrPeers(outer.Bytes(NL80211_PMSR_ATTR_PEERS)));
  return out;
}

core::Result<PmsrComplete> ParsePmsrComplete(const GenlMessage& message) {
  RTTLOC_RETURN_IF_ERROR(
      CheckCmd(message, {NL80211_CMD_PEER_MEASUREMENT_COMPLETE}, "PMSR complete"));
  RTTLOC_ASSIGN_OR_RETURN(
      auto attrs, AttrSet::Parse(message.attrs, kPmsrCompleteRules, "PEER_MEASUREMENT_COMPLETE"));
  PmsrComplete out;
  out.cookie = attrs.U64(NL80211_ATTR_COOKIE);
  if (attrs.Has(NL80211_ATTR_WIPHY)) out.wiphy = attrs.U32(NL80211_ATTR_WIPHY);
  if (attrs.Has(NL80211_ATTR_WDEV)) out.wdev = attrs.U64(NL80211_ATTR_WDEV);
  return out;
}

void WriteFtmPeer(const FtmPeerRequest& peer, AttrWriter& w) {
  w.PutMac(NL80211_PMSR_PEER_ATTR_ADDR, peer.addr);
  const size_t chan = w.BeginNested(NL80211_PMSR_PEER_ATTR_CHAN);
  w.PutU32(NL80211_ATTR_WIPHY_FREQ, static_cast<uint32_t>(peer.freq_mhz));
  w.PutU32(NL80211_ATTR_CHANNEL_WIDTH, static_cast<uint32_t>(peer.width));
  if (peer.center_freq1_mhz)
    w.PutU32(NL80211_ATTR_CENTER_FREQ1, static_cast<uint32_t>(peer.center_freq1_mhz));
  if (peer.center_freq2_mhz)
    w.PutU32(NL80211_ATTR_CENTER_FREQ2, static_cast<uint32_t>(peer.center_freq2_mhz));
  w.EndNested(chan);
  const size_t req = w.BeginNested(NL80211_PMSR_PEER_ATTR_REQ);
  const size_t data = w.BeginNested(NL80211_PMSR_REQ_ATTR_DATA);
  const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
  if (peer.asap) w.PutFlag(NL80211_PMSR_FTM_REQ_ATTR_ASAP);
  w.PutU32(NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE, static_cast<uint32_t>(peer.preamble));
  w.PutU8(NL80211_PMSR_FTM_REQ_ATTR_NUM_BURSTS_EXP, peer.num_bursts_exp);
  if (peer.burst_period_100ms)
    w.PutU16(NL80211_PMSR_FTM_REQ_ATTR_BURST_PERIOD, *peer.burst_period_100ms);
  if (peer.burst_duration) w.PutU8(NL80211_PMSR_FTM_REQ_ATTR_BURST_DURATION, *peer.burst_duration);
  w.PutU8(NL80211_PMSR_FTM_REQ_ATTR_FTMS_PER_BURST, peer.ftms_per_burst);
  if (peer.ftmr_retries) w.PutU8(NL80211_PMSR_FTM_REQ_ATTR_NUM_FTMR_RETRIES, *peer.ftmr_retries);
  if (peer.request_lci) w.PutFlag(NL80211_PMSR_FTM_REQ_ATTR_REQUEST_LCI);
  if (peer.request_civic) w.PutFlag(NL80211_PMSR_FTM_REQ_ATTR_REQUEST_CIVICLOC);
  if (peer.trigger_based) w.PutFlag(NL80211_PMSR_FTM_REQ_ATTR_TRIGGER_BASED);
  if (peer.non_trigger_based) w.PutFlag(NL80211_PMSR_FTM_REQ_ATTR_NON_TRIGGER_BASED);
  w.EndNested(ftm);
  w.EndNested(data);
  // Beside DATA, not inside it (iw's ap-tsf gets this wrong).
  if (peer.get_ap_tsf) w.PutFlag(NL80211_PMSR_REQ_ATTR_GET_AP_TSF);
  w.EndNested(req);
}

void WritePeerMeasurements(const PmsrStartRequest& request, AttrWriter& w) {
  const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
  const size_t peers = w.BeginNested(NL80211_PMSR_ATTR_PEERS);
  uint16_t index = 1;
  for (const FtmPeerRequest& peer : request.peers) {
    const size_t item = w.BeginNested(index++);
    WriteFtmPeer(peer, w);
    w.EndNested(item);
  }
  w.EndNested(peers);
  w.EndNested(pmsr);
}

core::Result<std::vector<FtmPeerRequest>> ParsePeerRequests(ByteView nest) {
  RTTLOC_ASSIGN_OR_RETURN(
      auto pmsr, AttrSet::Parse(nest, kPeerMeasurementsRules, "NL80211_ATTR_PEER_MEASUREMENTS"));
  std::vector<FtmPeerRequest> out;
  for (ByteView peers : pmsr.All(NL80211_PMSR_ATTR_PEERS)) {
    RTTLOC_ASSIGN_OR_RETURN(auto items, ArrayItems(peers, "NL80211_PMSR_ATTR_PEERS"));
    for (ByteView item : items) {
      RTTLOC_ASSIGN_OR_RETURN(auto peer, ParsePeerRequestItem(item, "PMSR peer request"));
      out.push_back(peer);
    }
  }
  return out;
}

core::Result<FtmPeerRequest> ParseFtmPeerRequest(ByteView peer_nest) {
  return ParsePeerRequestItem(peer_nest, "PMSR peer request");
}

GenlMessage BuildPmsrStart(const PmsrStartRequest& request) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_IFINDEX, request.ifindex);
  if (request.timeout_ms) w.PutU32(NL80211_ATTR_TIMEOUT, *request.timeout_ms);
  WritePeerMeasurements(request, w);
  return {NL80211_CMD_PEER_MEASUREMENT_START, w.Take()};
}

GenlMessage BuildGetInterfaces() { return {NL80211_CMD_GET_INTERFACE, {}}; }

GenlMessage BuildGetWiphy(std::optional<uint32_t> wiphy) {
  AttrWriter w;
  if (wiphy) w.PutU32(NL80211_ATTR_WIPHY, *wiphy);
  w.PutFlag(NL80211_ATTR_SPLIT_WIPHY_DUMP);
  return {NL80211_CMD_GET_WIPHY, w.Take()};
}

GenlMessage BuildTriggerScan(uint32_t ifindex, const std::vector<int>& freqs_mhz, bool active) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_IFINDEX, ifindex);
  if (active) {
    const size_t ssids = w.BeginNested(NL80211_ATTR_SCAN_SSIDS);
    w.Put(1, {});  // one zero-length SSID: the wildcard
    w.EndNested(ssids);
  }
  if (!freqs_mhz.empty()) {
    const size_t freqs = w.BeginNested(NL80211_ATTR_SCAN_FREQUENCIES);
    uint16_t index = 1;
    for (int f : freqs_mhz) w.PutU32(index++, static_cast<uint32_t>(f));
    w.EndNested(freqs);
  }
  return {NL80211_CMD_TRIGGER_SCAN, w.Take()};
}

GenlMessage BuildGetScan(uint32_t ifindex) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_IFINDEX, ifindex);
  return {NL80211_CMD_GET_SCAN, w.Take()};
}

const char* CommandName(uint8_t cmd) {
  switch (cmd) {
    case NL80211_CMD_GET_WIPHY:
      return "GET_WIPHY";
    case NL80211_CMD_NEW_WIPHY:
      return "NEW_WIPHY";
    case NL80211_CMD_GET_INTERFACE:
      return "GET_INTERFACE";
    case NL80211_CMD_NEW_INTERFACE:
      return "NEW_INTERFACE";
    case NL80211_CMD_DEL_INTERFACE:
      return "DEL_INTERFACE";
    case NL80211_CMD_SET_INTERFACE:
      return "SET_INTERFACE";
    case NL80211_CMD_GET_SCAN:
      return "GET_SCAN";
    case NL80211_CMD_TRIGGER_SCAN:
      return "TRIGGER_SCAN";
    case NL80211_CMD_NEW_SCAN_RESULTS:
      return "NEW_SCAN_RESULTS";
    case NL80211_CMD_SCAN_ABORTED:
      return "SCAN_ABORTED";
    case NL80211_CMD_PEER_MEASUREMENT_START:
      return "PEER_MEASUREMENT_START";
    case NL80211_CMD_PEER_MEASUREMENT_RESULT:
      return "PEER_MEASUREMENT_RESULT";
    case NL80211_CMD_PEER_MEASUREMENT_COMPLETE:
      return "PEER_MEASUREMENT_COMPLETE";
    default:
      return "nl80211 command";
  }
}

const char* PmsrStatusName(uint32_t status) {
  switch (status) {
    case NL80211_PMSR_STATUS_SUCCESS:
      return "success";
    case NL80211_PMSR_STATUS_REFUSED:
      return "refused";
    case NL80211_PMSR_STATUS_TIMEOUT:
      return "timeout";
    case NL80211_PMSR_STATUS_FAILURE:
      return "failure";
    default:
      return "unknown status";
  }
}

const char* FtmFailureName(uint32_t reason) {
  switch (reason) {
    case NL80211_PMSR_FTM_FAILURE_UNSPECIFIED:
      return "unspecified";
    case NL80211_PMSR_FTM_FAILURE_NO_RESPONSE:
      return "no_response";
    case NL80211_PMSR_FTM_FAILURE_REJECTED:
      return "rejected";
    case NL80211_PMSR_FTM_FAILURE_WRONG_CHANNEL:
      return "wrong_channel";
    case NL80211_PMSR_FTM_FAILURE_PEER_NOT_CAPABLE:
      return "peer_not_capable";
    case NL80211_PMSR_FTM_FAILURE_INVALID_TIMESTAMP:
      return "invalid_timestamp";
    case NL80211_PMSR_FTM_FAILURE_PEER_BUSY:
      return "peer_busy";
    case NL80211_PMSR_FTM_FAILURE_BAD_CHANGED_PARAMS:
      return "bad_changed_params";
    default:
      return "unknown_reason";
  }
}

}  // namespace rttloc::nl80211
