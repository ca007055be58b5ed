// Hand-built nl80211 messages as the kernel sends them (net/wireless/nl80211.c, pmsr.c), for the
// codec and backend tests. Each builder takes the fields a test varies and fills the rest.
#ifndef RTTLOC_TESTS_NL80211_KERNEL_MESSAGES_H_
#define RTTLOC_TESTS_NL80211_KERNEL_MESSAGES_H_

#include <linux/nl80211.h>

#include <optional>
#include <string>
#include <vector>

#include "core/mac.h"
#include "nl80211/attr.h"
#include "nl80211/codec.h"
#include "nl80211/netlink.h"

namespace rttloc::nl80211::testing {

inline core::MacAddress Mac(const char* text) { return *core::ParseMac(text); }

struct FtmCapaSpec {
  uint32_t max_peers = 4;
  bool asap = true, non_asap = true;
  uint32_t preambles = (1u << 0) | (1u << 1) | (1u << 2) | (1u << 4);
  uint32_t bandwidths = (1u << 0) | (1u << 1) | (1u << 2) | (1u << 3);
  std::optional<uint32_t> max_bursts_exponent;
  std::optional<uint32_t> max_ftms_per_burst;
  bool trigger_based = false, non_trigger_based = false, lci = false, civic = false;
};

inline void WritePmsrCapa(const FtmCapaSpec& spec, AttrWriter& w) {
  const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
  w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, spec.max_peers);
  w.PutFlag(NL80211_PMSR_ATTR_RANDOMIZE_MAC_ADDR);
  const size_t types = w.BeginNested(NL80211_PMSR_ATTR_TYPE_CAPA);
  const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
  if (spec.asap) w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_ASAP);
  if (spec.non_asap) w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_NON_ASAP);
  if (spec.lci) w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_REQ_LCI);
  if (spec.civic) w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_REQ_CIVICLOC);
  w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES, spec.preambles);
  w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS, spec.bandwidths);
  if (spec.max_bursts_exponent)
    w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_MAX_BURSTS_EXPONENT, *spec.max_bursts_exponent);
  if (spec.max_ftms_per_burst)
    w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_MAX_FTMS_PER_BURST, *spec.max_ftms_per_burst);
  if (spec.trigger_based) w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_TRIGGER_BASED);
  if (spec.non_trigger_based) w.PutFlag(NL80211_PMSR_FTM_CAPA_ATTR_NON_TRIGGER_BASED);
  w.EndNested(ftm);
  w.EndNested(types);
  w.EndNested(pmsr);
}

// The split dump: part 0 has the name, a later part the PMSR capability, another the features.
inline std::vector<GenlMessage> WiphyDump(uint32_t wiphy, const std::string& name,
                                          std::optional<FtmCapaSpec> ftm,
                                          Bytes ext_features = {0, 0, 0, 0, 1}) {
  std::vector<GenlMessage> parts;
  AttrWriter a;
  a.PutU32(NL80211_ATTR_WIPHY, wiphy);
  a.PutString(NL80211_ATTR_WIPHY_NAME, name);
  a.PutU32(NL80211_ATTR_GENERATION, 7);
  parts.push_back({NL80211_CMD_NEW_WIPHY, a.Take()});
  AttrWriter b;
  b.PutU32(NL80211_ATTR_WIPHY, wiphy);
  b.PutString(NL80211_ATTR_WIPHY_NAME, name);
  b.Put(NL80211_ATTR_EXT_FEATURES, ext_features);
  parts.push_back({NL80211_CMD_NEW_WIPHY, b.Take()});
  if (ftm) {
    AttrWriter c;
    c.PutU32(NL80211_ATTR_WIPHY, wiphy);
    c.PutString(NL80211_ATTR_WIPHY_NAME, name);
    WritePmsrCapa(*ftm, c);
    parts.push_back({NL80211_CMD_NEW_WIPHY, c.Take()});
  }
  return parts;
}

inline GenlMessage InterfaceMessage(uint32_t ifindex, const std::string& name, uint32_t wiphy,
                                    const char* mac = "02:00:00:00:01:00",
                                    uint8_t cmd = NL80211_CMD_NEW_INTERFACE,
                                    uint32_t iftype = NL80211_IFTYPE_STATION) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_IFINDEX, ifindex);
  w.PutString(NL80211_ATTR_IFNAME, name);
  w.PutU32(NL80211_ATTR_WIPHY, wiphy);
  w.PutU32(NL80211_ATTR_IFTYPE, iftype);
  w.PutU64(NL80211_ATTR_WDEV, (uint64_t{wiphy} << 32) | 1);
  w.PutMac(NL80211_ATTR_MAC, Mac(mac));
  w.PutU32(NL80211_ATTR_GENERATION, 3);
  return {cmd, w.Take()};
}

// IEs: SSID, optional HT / VHT Operation, Extended Capabilities with bit 70.
struct IeSpec {
  std::string ssid = "rttloc-test";
  bool ftm_responder = true;
  int ht_secondary = -1;  // -1: no HT Operation; 0 none; 1 above; 3 below
  int vht_width = -1;     // -1: no VHT Operation
  int vht_seg0 = 0, vht_seg1 = 0;
  bool rm_ftm_range_report = false;
};

inline Bytes BuildIes(const IeSpec& spec) {
  Bytes ies;
  auto add = [&ies](std::initializer_list<int> bytes) {
    for (int b : bytes) ies.push_back(static_cast<uint8_t>(b));
  };
  add({0, static_cast<int>(spec.ssid.size())});
  for (char c : spec.ssid) ies.push_back(static_cast<uint8_t>(c));
  add({1, 4, 0x82, 0x84, 0x8b, 0x96});  // Supported Rates
  if (spec.ht_secondary >= 0) {
    add({61, 22, 36, spec.ht_secondary | (spec.ht_secondary ? 0x4 : 0)});
    for (int i = 0; i < 20; ++i) ies.push_back(0);
  }
  if (spec.vht_width >= 0) add({192, 5, spec.vht_width, spec.vht_seg0, spec.vht_seg1, 0xfc, 0xff});
  if (spec.rm_ftm_range_report) add({70, 5, 0, 0, 0, 0, 0x04});
  add({127, 10, 0, 0, 0, 0, 0, 0, 0, 0, spec.ftm_responder ? 0x40 : 0, 0});
  return ies;
}

inline GenlMessage ScanResultMessage(uint32_t ifindex, const char* bssid, uint32_t freq_mhz,
                                     int32_t signal_mbm, const Bytes& ies,
                                     std::optional<uint64_t> last_seen_ns = 9'325'000'000) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_GENERATION, 11);
  w.PutU32(NL80211_ATTR_IFINDEX, ifindex);
  w.PutU64(NL80211_ATTR_WDEV, 1);
  const size_t bss = w.BeginNested(NL80211_ATTR_BSS);
  w.PutMac(NL80211_BSS_BSSID, Mac(bssid));
  w.PutU32(NL80211_BSS_FREQUENCY, freq_mhz);
  w.PutU64(NL80211_BSS_TSF, 123456);
  w.PutU16(NL80211_BSS_BEACON_INTERVAL, 100);
  w.PutU16(NL80211_BSS_CAPABILITY, 0x0401);
  w.Put(NL80211_BSS_INFORMATION_ELEMENTS, ies);
  w.PutS32(NL80211_BSS_SIGNAL_MBM, signal_mbm);
  w.PutU32(NL80211_BSS_SEEN_MS_AGO, 40);
  w.Put(NL80211_BSS_BEACON_IES, ies);
  if (last_seen_ns) w.PutU64(NL80211_BSS_LAST_SEEN_BOOTTIME, *last_seen_ns);
  w.EndNested(bss);
  return {NL80211_CMD_NEW_SCAN_RESULTS, w.Take()};
}

inline GenlMessage ScanNoticeMessage(uint8_t cmd, uint32_t ifindex, uint32_t wiphy = 0) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_WIPHY, wiphy);
  w.PutU32(NL80211_ATTR_IFINDEX, ifindex);
  w.PutU64(NL80211_ATTR_WDEV, 1);
  return {cmd, w.Take()};
}

struct PeerSpec {
  const char* addr = "02:00:00:00:00:00";
  uint32_t status = NL80211_PMSR_STATUS_SUCCESS;
  uint64_t host_time_ns = 12'000'000'000;
  bool final = true;
  std::optional<uint32_t> fail_reason;
  std::optional<uint32_t> busy_retry_s;
  std::optional<int64_t> rtt_avg_ps = 33356;
  std::optional<uint64_t> rtt_variance_ps2 = 400;
  std::optional<int64_t> dist_avg_mm;
  std::optional<int32_t> rssi_avg_half_dbm = -90;
  std::optional<uint32_t> attempts = 8, successes = 8;
};

inline void WritePeerResult(const PeerSpec& p, AttrWriter& w) {
  w.PutMac(NL80211_PMSR_PEER_ATTR_ADDR, Mac(p.addr));
  const size_t resp = w.BeginNested(NL80211_PMSR_PEER_ATTR_RESP);
  w.PutU32(NL80211_PMSR_RESP_ATTR_STATUS, p.status);
  w.PutU64(NL80211_PMSR_RESP_ATTR_HOST_TIME, p.host_time_ns);
  if (p.final) w.PutFlag(NL80211_PMSR_RESP_ATTR_FINAL);
  const size_t data = w.BeginNested(NL80211_PMSR_RESP_ATTR_DATA);
  const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
  if (p.status == NL80211_PMSR_STATUS_FAILURE) {
    w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_FAIL_REASON, p.fail_reason.value_or(0));
    if (p.busy_retry_s) w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_BUSY_RETRY_TIME, *p.busy_retry_s);
  } else {
    w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_BURST_INDEX, 0);
    if (p.attempts) w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_ATTEMPTS, *p.attempts);
    if (p.successes) w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_NUM_FTMR_SUCCESSES, *p.successes);
    w.PutU8(NL80211_PMSR_FTM_RESP_ATTR_NUM_BURSTS_EXP, 0);
    w.PutU8(NL80211_PMSR_FTM_RESP_ATTR_BURST_DURATION, 15);
    w.PutU8(NL80211_PMSR_FTM_RESP_ATTR_FTMS_PER_BURST, 2);
    if (p.rssi_avg_half_dbm) w.PutS32(NL80211_PMSR_FTM_RESP_ATTR_RSSI_AVG, *p.rssi_avg_half_dbm);
    w.Put(NL80211_PMSR_FTM_RESP_ATTR_PAD, {});
    if (p.rtt_avg_ps) w.PutS64(NL80211_PMSR_FTM_RESP_ATTR_RTT_AVG, *p.rtt_avg_ps);
    w.Put(NL80211_PMSR_FTM_RESP_ATTR_PAD, {});
    if (p.rtt_variance_ps2) w.PutU64(NL80211_PMSR_FTM_RESP_ATTR_RTT_VARIANCE, *p.rtt_variance_ps2);
    if (p.dist_avg_mm) w.PutS64(NL80211_PMSR_FTM_RESP_ATTR_DIST_AVG, *p.dist_avg_mm);
  }
  w.EndNested(ftm);
  w.EndNested(data);
  w.EndNested(resp);
}

inline GenlMessage PmsrResultMessage(uint64_t cookie, const PeerSpec& peer) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_WIPHY, 2);
  w.PutU64(NL80211_ATTR_WDEV, 0x200000001);
  w.PutU64(NL80211_ATTR_COOKIE, cookie);
  const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
  const size_t peers = w.BeginNested(NL80211_PMSR_ATTR_PEERS);
  const size_t item = w.BeginNested(1);
  WritePeerResult(peer, w);
  w.EndNested(item);
  w.EndNested(peers);
  w.EndNested(pmsr);
  return {NL80211_CMD_PEER_MEASUREMENT_RESULT, w.Take()};
}

inline GenlMessage PmsrCompleteMessage(uint64_t cookie) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_WIPHY, 2);
  w.PutU64(NL80211_ATTR_WDEV, 0x200000001);
  w.PutU64(NL80211_ATTR_COOKIE, cookie);
  return {NL80211_CMD_PEER_MEASUREMENT_COMPLETE, w.Take()};
}

}  // namespace rttloc::nl80211::testing

#endif  // RTTLOC_TESTS_NL80211_KERNEL_MESSAGES_H_
