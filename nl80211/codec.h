// The nl80211 codec: builds the requests rttloc sends (interface and split wiphy dumps, scans,
// PEER_MEASUREMENT_START) and parses what the kernel sends back (interfaces, wiphy capabilities
// including the peer-measurement FTM capability, scan results and their IEs, scan and interface
// events, PMSR results and completion). Pure: bytes in, values out, every attribute checked.
// Attribute meanings and units follow include/uapi/linux/nl80211.h (the system's copy, 6.1).
#ifndef RTTLOC_NL80211_CODEC_H_
#define RTTLOC_NL80211_CODEC_H_

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/mac.h"
#include "core/ranging.h"
#include "core/result.h"
#include "nl80211/attr.h"
#include "nl80211/netlink.h"

namespace rttloc::nl80211 {

// enum nl80211_chan_width values.
enum class ChanWidth : uint32_t {
  k20NoHt = 0,
  k20 = 1,
  k40 = 2,
  k80 = 3,
  k80P80 = 4,
  k160 = 5,
  k5 = 6,
  k10 = 7,
  k320 = 13,
};
int ChanWidthMhz(ChanWidth width);           // 80+80 counts as 160
const char* ChanWidthName(ChanWidth width);  // "20", "20-noht", "40", "80", "80+80", "160", ...

// enum nl80211_preamble values.
enum class Preamble : uint32_t { kLegacy = 0, kHt = 1, kVht = 2, kDmg = 3, kHe = 4 };
const char* PreambleName(Preamble preamble);

// NL80211_PMSR_ATTR_TYPE_CAPA / FTM, as the kernel sends it (net/wireless/nl80211.c,
// nl80211_send_pmsr_ftm_capa). One-sided RTT has no nl80211 attribute: `one_sided` stays false
// for every upstream driver and is the hook for one that offers it.
struct FtmCapabilities {
  uint32_t max_peers = 0;
  bool report_ap_tsf = false;
  bool randomize_mac = false;
  bool asap = false;
  bool non_asap = false;
  bool request_lci = false;
  bool request_civic = false;
  bool trigger_based = false;
  bool non_trigger_based = false;
  uint32_t preambles = 0;                       // bitmap of BIT(enum nl80211_preamble)
  uint32_t bandwidths = 0;                      // bitmap of BIT(enum nl80211_chan_width)
  std::optional<uint32_t> max_bursts_exponent;  // absent: any
  std::optional<uint32_t> max_ftms_per_burst;   // absent: any
  bool one_sided = false;

  bool HasPreamble(Preamble p) const { return preambles & (1u << static_cast<uint32_t>(p)); }
  bool HasBandwidth(ChanWidth w) const { return bandwidths & (1u << static_cast<uint32_t>(w)); }
  std::vector<std::string> BandwidthNames() const;  // "20", "40", ... (for the Device object)
};

struct WiphyInfo {
  uint32_t index = 0;
  std::string name;                    // as text (EscapeText)
  bool pmsr = false;                   // NL80211_ATTR_PEER_MEASUREMENTS present at all
  std::optional<FtmCapabilities> ftm;  // present: the wiphy is an FTM initiator
  Bytes ext_features;
  bool HasExtFeature(unsigned bit) const;
};

// One message of a split wiphy dump, merged into the entry for its NL80211_ATTR_WIPHY.
core::Result<void> MergeWiphyMessage(const GenlMessage& message,
                                     std::map<uint32_t, WiphyInfo>& wiphys);
core::Result<FtmCapabilities> ParsePmsrCapabilities(ByteView nest);

struct InterfaceInfo {
  uint32_t ifindex = 0;
  std::string name;         // as text (EscapeText): a Linux name may hold any byte but '/', ':'
  std::string kernel_name;  // and white space; these are the bytes, for ioctls and Interface=
  uint32_t wiphy = 0;
  uint64_t wdev = 0;
  core::MacAddress address;
  uint32_t iftype = 0;  // enum nl80211_iftype (2 = station)
};
// GET_INTERFACE replies and NEW_INTERFACE / DEL_INTERFACE events.
core::Result<InterfaceInfo> ParseInterface(const GenlMessage& message);

// What the IEs of a BSS say (IEEE 802.11-2020 9.4.2): SSID, Extended Capabilities bit 70 (FTM
// responder), RM Enabled Capabilities, and the operating channel from HT/VHT/HE Operation.
struct IeInfo {
  std::string ssid;
  bool ftm_responder = false;  // Extended Capabilities bit 70
  bool ftm_initiator = false;  // bit 71
  std::optional<std::array<uint8_t, 5>> rm_capabilities;
  bool ftm_range_report = false;  // RM Enabled Capabilities bit 34
  bool ht = false, vht = false, he = false;
  ChanWidth width = ChanWidth::k20NoHt;
  int center_freq1_mhz = 0;  // 0: the primary frequency
  int center_freq2_mhz = 0;
};
// Walks the element list; a truncated element is an error. `primary_mhz` places channel numbers.
core::Result<IeInfo> ParseIes(ByteView ies, int primary_mhz);
int ChannelToFreqMhz(int channel, int primary_mhz);  // the band is the primary frequency's

struct BssInfo {
  core::ScanBss bss;  // bssid, freq_mhz, signal_dbm, ssid, ftm_responder, bw_mhz
  uint32_t ifindex = 0;
  ChanWidth width = ChanWidth::k20NoHt;
  int center_freq1_mhz = 0;
  int center_freq2_mhz = 0;
  std::optional<uint64_t> last_seen_boottime_ns;
  std::optional<uint32_t> seen_ms_ago;
  bool ht = false, vht = false, he = false;
  bool ftm_range_report = false;
  bool has_signal = false;
};
// One NEW_SCAN_RESULTS message of a GET_SCAN dump.
core::Result<BssInfo> ParseScanResult(const GenlMessage& message);

// TRIGGER_SCAN / NEW_SCAN_RESULTS / SCAN_ABORTED on the "scan" group.
struct ScanNotice {
  uint8_t cmd = 0;
  std::optional<uint32_t> ifindex;
  std::optional<uint32_t> wiphy;
  std::optional<uint64_t> wdev;
};
core::Result<ScanNotice> ParseScanNotice(const GenlMessage& message);

// One peer's entry of PEER_MEASUREMENT_RESULT (enum nl80211_peer_measurement_ftm_resp).
struct PmsrPeerResult {
  core::MacAddress addr;
  uint32_t status = 0;                   // enum nl80211_peer_measurement_status
  std::optional<uint64_t> host_time_ns;  // CLOCK_BOOTTIME
  std::optional<uint64_t> ap_tsf_us;
  bool final = false;
  bool has_ftm = false;
  std::optional<uint32_t> fail_reason;
  std::optional<uint32_t> busy_retry_s;
  std::optional<uint32_t> burst_index;
  std::optional<uint32_t> attempts;
  std::optional<uint32_t> successes;
  uint8_t num_bursts_exp = 0, burst_duration = 0, ftms_per_burst = 0;
  std::optional<int32_t> rssi_avg_half_dbm;
  std::optional<int32_t> rssi_spread_half_dbm;
  std::optional<int64_t> rtt_avg_ps;
  std::optional<uint64_t> rtt_variance_ps2;
  std::optional<uint64_t> rtt_spread_ps;
  std::optional<int64_t> dist_avg_mm;
  std::optional<uint64_t> dist_variance_mm2;
  std::optional<uint64_t> dist_spread_mm;
  Bytes lci, civic;
};
struct PmsrResultMessage {
  uint64_t cookie = 0;
  std::optional<uint32_t> wiphy;
  std::optional<uint64_t> wdev;
  std::vector<PmsrPeerResult> peers;
};
core::Result<PmsrResultMessage> ParsePmsrResult(const GenlMessage& message);
// The NL80211_PMSR_ATTR_PEERS array alone (what hwsim's REPORT_PMSR also carries).
core::Result<std::vector<PmsrPeerResult>> ParsePmsrPeers(ByteView peers_nest);

struct PmsrComplete {
  uint64_t cookie = 0;
  std::optional<uint32_t> wiphy;
  std::optional<uint64_t> wdev;
};
core::Result<PmsrComplete> ParsePmsrComplete(const GenlMessage& message);

// A PEER_MEASUREMENT_START request (net/wireless/pmsr.c rules in docs/nl80211.md).
struct FtmPeerRequest {
  core::MacAddress addr;
  int freq_mhz = 0;
  ChanWidth width = ChanWidth::k20NoHt;
  int center_freq1_mhz = 0;  // required above 20 MHz
  int center_freq2_mhz = 0;  // 80+80 only
  Preamble preamble = Preamble::kLegacy;
  bool asap = true;
  uint8_t num_bursts_exp = 0;
  std::optional<uint16_t> burst_period_100ms;
  std::optional<uint8_t> burst_duration;
  uint8_t ftms_per_burst = 0;
  std::optional<uint8_t> ftmr_retries;
  bool request_lci = false, request_civic = false;
  bool trigger_based = false, non_trigger_based = false;
  bool get_ap_tsf = false;
};
struct PmsrStartRequest {
  uint32_t ifindex = 0;
  std::optional<uint32_t> timeout_ms;
  std::vector<FtmPeerRequest> peers;
};
GenlMessage BuildPmsrStart(const PmsrStartRequest& request);
// The NL80211_ATTR_PEER_MEASUREMENTS nest on its own, and the parser of one (used by the hwsim
// medium, which receives the request back from the kernel, and by the tests).
void WritePeerMeasurements(const PmsrStartRequest& request, AttrWriter& out);
core::Result<std::vector<FtmPeerRequest>> ParsePeerRequests(ByteView peer_measurements_nest);
// One peer nest (ADDR, CHAN, REQ): hwsim forwards each peer as a repeated NL80211_PMSR_ATTR_PEERS.
core::Result<FtmPeerRequest> ParseFtmPeerRequest(ByteView peer_nest);
void WriteFtmPeer(const FtmPeerRequest& peer, AttrWriter& out);

GenlMessage BuildGetInterfaces();
GenlMessage BuildGetWiphy(std::optional<uint32_t> wiphy);  // split dump
GenlMessage BuildTriggerScan(uint32_t ifindex, const std::vector<int>& freqs_mhz, bool active);
GenlMessage BuildGetScan(uint32_t ifindex);

// Bytes from the kernel as text that JSON and D-Bus accept (an SSID is any 32 octets, a firmware
// version any 32 chars): printable ASCII and well-formed UTF-8 are kept, and every other byte
// (controls, NUL, a broken sequence, and '\' itself) is written \xNN, as iw writes SSIDs.
std::string EscapeText(std::string_view bytes);

// Names for logs and errors.
const char* CommandName(uint8_t cmd);
const char* PmsrStatusName(uint32_t status);
const char* FtmFailureName(uint32_t reason);

}  // namespace rttloc::nl80211

#endif  // RTTLOC_NL80211_CODEC_H_
