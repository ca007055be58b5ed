#include "core/ap_table.h"

#include <algorithm>

namespace rttloc::core {

std::string_view ApStateName(ApState state) {
  switch (state) {
    case ApState::kCandidate:
      return "candidate";
    case ApState::kResponding:
      return "responding";
    case ApState::kNotResponding:
      return "not-responding";
    case ApState::kUnusable:
      return "unusable";
  }
  return "?";
}

std::optional<double> ApRecord::LastSeen() const {
  if (last_scan_s && last_success_s) return std::max(*last_scan_s, *last_success_s);
  return last_scan_s ? last_scan_s : last_success_s;
}

Result<ApState> ParseApState(std::string_view name) {
  for (ApState state :
       {ApState::kCandidate, ApState::kResponding, ApState::kNotResponding, ApState::kUnusable}) {
    if (ApStateName(state) == name) return state;
  }
  return MakeError(ErrorCode::kParse, "unknown AP state '" + std::string(name) + "'");
}

ApState ApRecord::State(double now_s, double keep_alive_s) const {
  if (!sub_band) return ApState::kUnusable;
  if (last_result_s && now_s - *last_result_s <= keep_alive_s) {
    return last_status == RangeStatus::kSuccess ? ApState::kResponding : ApState::kNotResponding;
  }
  return ApState::kCandidate;
}

ApTable::ApTable(const Site& site) {
  for (size_t ap = 0; ap < site.aps.size(); ++ap) {
    for (const MacAddress& bssid : site.aps[ap].bssids) {
      ApRecord record;
      record.bssid = bssid;
      record.ap_index = static_cast<int>(ap);
      index_[bssid] = records_.size();
      records_.push_back(record);
    }
  }
}

const ApRecord* ApTable::Find(const MacAddress& bssid) const {
  auto it = index_.find(bssid);
  return it == index_.end() ? nullptr : &records_[it->second];
}

ApRecord* ApTable::FindMutable(const MacAddress& bssid) {
  auto it = index_.find(bssid);
  return it == index_.end() ? nullptr : &records_[it->second];
}

void ApTable::OnScan(const ScanEvent& event) {
  for (const ScanBss& bss : event.bss) {
    ApRecord* record = FindMutable(bss.bssid);
    if (record == nullptr) {
      ++unknown_bssids_seen_;
      continue;
    }
    record->freq_mhz = bss.freq_mhz;
    record->sub_band = SubBandFromFrequency(bss.freq_mhz);
    record->bw_mhz = bss.bw_mhz;
    record->ftm_responder = bss.ftm_responder;
    record->last_scan_s = event.t_s;
    record->scan_signal_dbm = bss.signal_dbm;
  }
}

void ApTable::OnRequest(const RangeRequest& request, double t_s) {
  for (const RangeTarget& target : request.targets) {
    if (ApRecord* record = FindMutable(target.bssid)) record->last_request_s = t_s;
  }
}

void ApTable::OnResult(const RangeResult& result, double t_s, std::optional<double> offset_m) {
  ApRecord* record = FindMutable(result.bssid);
  if (record == nullptr) {
    ++unknown_bssids_seen_;
    return;
  }
  record->last_result_s = t_s;
  record->last_status = result.status;
  record->last_mode = result.mode;
  if (!record->freq_mhz && result.freq_mhz > 0) {
    record->freq_mhz = result.freq_mhz;
    record->sub_band = SubBandFromFrequency(result.freq_mhz);
    record->bw_mhz = result.bw_mhz;
  }
  if (result.status == RangeStatus::kSuccess) {
    record->last_success_s = t_s;
    record->last_range_m = result.dist_m;
    record->offset_m = offset_m;
    if (offset_m) record->last_corrected_m = result.dist_m - *offset_m;
    if (result.mode == RangingMode::kTwoSided) record->two_sided_answered = true;
  }
}

}  // namespace rttloc::core
