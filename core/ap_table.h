// What the pipeline knows about each BSSID of the site: where its AP is (from the site file) and
// what scans and ranging said about it (frequency, band, signal, when last seen, whether it
// answers).
#ifndef RTTLOC_CORE_AP_TABLE_H_
#define RTTLOC_CORE_AP_TABLE_H_

#include <optional>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/band.h"
#include "core/ranging.h"
#include "core/site.h"

namespace rttloc::core {

// As published on D-Bus (DESIGN.md sec. 6).
enum class ApState { kCandidate, kResponding, kNotResponding, kUnusable };
std::string_view ApStateName(ApState state);  // "candidate", "responding", ...
Result<ApState> ParseApState(std::string_view name);

struct ApRecord {
  MacAddress bssid;
  int ap_index = 0;  // into Site::aps
  // From scans (or from range results when no scan has been seen).
  std::optional<int> freq_mhz;
  std::optional<SubBand> sub_band;
  int bw_mhz = 20;
  bool ftm_responder = false;
  std::optional<double> last_scan_s;
  double scan_signal_dbm = -100.0;
  // From ranging.
  std::optional<double> last_request_s;
  std::optional<double> last_result_s;
  std::optional<double> last_success_s;
  RangeStatus last_status = RangeStatus::kNoResponse;
  RangingMode last_mode = RangingMode::kTwoSided;
  bool two_sided_answered = false;  // ever gave a two-sided result
  double last_range_m = 0.0;        // raw
  double last_corrected_m = 0.0;    // offset subtracted
  std::optional<double> offset_m;   // the offset last applied

  // Seen in a scan or heard while ranging (Horn 2022 sec. 9, "time last seen").
  std::optional<double> LastSeen() const;
  ApState State(double now_s, double keep_alive_s) const;
};

class ApTable {
 public:
  explicit ApTable(const Site& site);

  // BSSIDs that are not in the site are counted and otherwise ignored.
  void OnScan(const ScanEvent& event);
  void OnRequest(const RangeRequest& request, double t_s);
  // `offset_m` is the offset the pipeline subtracted (nullopt if none is known).
  void OnResult(const RangeResult& result, double t_s, std::optional<double> offset_m);

  const std::vector<ApRecord>& records() const { return records_; }
  const ApRecord* Find(const MacAddress& bssid) const;
  size_t unknown_bssids_seen() const { return unknown_bssids_seen_; }

 private:
  ApRecord* FindMutable(const MacAddress& bssid);

  std::vector<ApRecord> records_;
  std::unordered_map<MacAddress, size_t, MacHash> index_;
  size_t unknown_bssids_seen_ = 0;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_AP_TABLE_H_
