// What radios report: scan observations and ranging results, as plain values (no libnl types).
#ifndef RTTLOC_CORE_RANGING_H_
#define RTTLOC_CORE_RANGING_H_

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/mac.h"
#include "core/result.h"

namespace rttloc::core {

// One-sided: the initiator times its own frame against the AP's ACK, so the AP's turn-around time
// (about SIFS) stays in the range. Two-sided: IEEE 802.11mc FTM, the AP reports its own timestamps.
enum class RangingMode { kOneSided, kTwoSided };
std::string_view RangingModeName(RangingMode mode);  // "one_sided", "two_sided"
Result<RangingMode> ParseRangingMode(std::string_view name);

enum class RangeStatus { kSuccess, kNoResponse, kFailed };
std::string_view RangeStatusName(RangeStatus status);  // "success", "no_response", "failed"
Result<RangeStatus> ParseRangeStatus(std::string_view name);

struct RangeResult {
  MacAddress bssid;
  RangeStatus status = RangeStatus::kNoResponse;
  std::string reason;  // why it failed, when status is kFailed
  RangingMode mode = RangingMode::kTwoSided;
  int freq_mhz = 0;
  int bw_mhz = 20;
  double dist_m = 0.0;  // raw reported range, offset included; meaningful when kSuccess
  std::optional<double> dist_sd_m;
  std::optional<double> rssi_dbm;
  int attempts = 0;
  int successes = 0;
};

struct ScanBss {
  MacAddress bssid;
  int freq_mhz = 0;
  double signal_dbm = 0.0;
  std::string ssid;
  bool ftm_responder = false;  // advertised in Extended Capabilities; a hint only
  int bw_mhz = 20;
};

struct ScanEvent {
  double t_s = 0.0;
  std::vector<ScanBss> bss;
  // When each BSS was last heard (same clock as t_s), parallel to `bss`, where the radio knows it
  // (nl80211: the BSS's last-seen time); empty: every BSS was heard at t_s. An entry whose time is
  // not newer than the last one used for its BSSID is a cached level and is not used again.
  std::vector<double> seen_s;
};

struct RangeEvent {
  double t_s = 0.0;
  std::vector<RangeResult> results;
};

// Where the device really was, for evaluation only: never reaches the filter.
struct TruthEvent {
  double t_s = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // z is height above the level's floor
  int level = 0;
  bool has_z = false;  // z was given; otherwise the device is at its usual height
};

// A ranging request: the targets and how to range them.
struct RangeTarget {
  MacAddress bssid;
  int freq_mhz = 0;
  int bw_mhz = 20;
  RangingMode mode = RangingMode::kTwoSided;
};

struct RangeRequest {
  std::vector<RangeTarget> targets;
  int burst_size = 2;  // FTM frames (or one-sided exchanges) per target
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_RANGING_H_
