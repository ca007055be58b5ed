// Choosing which APs to range to (Horn 2022 sec. 9, DESIGN.md sec. 3). Each rule is its own
// function so that tests and logs can say why a BSSID was or was not picked:
//  1. exclusion: unknown position (not in the site), never heard, heard longer ago than the
//  keep-alive
//     window (scans are best effort), no usable band, DFS when the initiator cannot range there;
//  2. one BSSID per (AP, band family): same-channel BSSIDs of one AP give nearly the same range;
//  3. ranking by strategy: time last seen in a scan (default; a BSSID heard only while ranging
//     ranks by that time), distance from the estimate, or scan RSSI. Ranking by scan time rather
//     than by the last answer matters: APs that keep answering would otherwise hold every slot,
//     while all APs heard in the latest scan tie and take turns (ties go to the BSSID requested
//     longest ago), so the filter hears from every AP in reach every few requests;
//  4. at most MaxTargets (and the radio's max peers).
#ifndef RTTLOC_CORE_SELECTOR_H_
#define RTTLOC_CORE_SELECTOR_H_

#include <Eigen/Core>
#include <optional>
#include <string_view>
#include <vector>

#include "core/ap_table.h"
#include "core/radio.h"

namespace rttloc::core {

enum class SelectionStrategy { kLastSeen, kDistance, kRssi };
std::string_view SelectionStrategyName(SelectionStrategy strategy);  // "last-seen", ...
Result<SelectionStrategy> ParseSelectionStrategy(std::string_view name);

struct SelectionOptions {
  SelectionStrategy strategy = SelectionStrategy::kLastSeen;
  int max_targets = 10;
  double keep_alive_s = 10.0;
  Result<void> Validate() const;
};

enum class Exclusion { kNeverHeard, kExpired, kNoBand, kDfs, kNoMode };
std::string_view ExclusionName(Exclusion reason);

struct SelectionContext {
  double now_s = 0.0;
  std::optional<Eigen::Vector2d> position_m;  // the current estimate, for the distance strategy
  RadioCapabilities capabilities;
};

// Rule 1: why `record` cannot be a target now, or nullopt if it can.
std::optional<Exclusion> ExcludeReason(const ApRecord& record, const SelectionContext& context,
                                       const SelectionOptions& options);

// Which mode to range a BSSID with: two-sided if it advertises or has given FTM, else one-sided
// where the initiator has it (legacy APs only acknowledge), else two-sided (many answer without
// advertising). nullopt if the radio offers neither.
std::optional<RangingMode> ChooseMode(const ApRecord& record,
                                      const RadioCapabilities& capabilities);

// Rule 2: keeps, per (AP, band family), the BSSID that answered most recently, else the one seen
// most recently, else the lowest address.
std::vector<const ApRecord*> KeepOnePerApAndBand(std::vector<const ApRecord*> records);

// Rule 3: best first. Ties go to the BSSID requested longest ago, so equal candidates take turns.
void RankCandidates(std::vector<const ApRecord*>& records, SelectionStrategy strategy,
                    const SelectionContext& context, const std::vector<SiteAp>& site_aps);

struct Selection {
  std::vector<RangeTarget> targets;
  std::vector<std::pair<MacAddress, Exclusion>> excluded;
};

// Rules 1-4 in order.
Selection SelectTargets(const ApTable& table, const std::vector<SiteAp>& site_aps,
                        const SelectionContext& context, const SelectionOptions& options);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SELECTOR_H_
