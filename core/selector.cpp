#include "core/selector.h"

#include <algorithm>
#include <map>
#include <string>

namespace rttloc::core {
namespace {

double OrMinusInfinity(const std::optional<double>& t) { return t.value_or(-1e300); }

}  // namespace

std::string_view SelectionStrategyName(SelectionStrategy strategy) {
  switch (strategy) {
    case SelectionStrategy::kLastSeen:
      return "last-seen";
    case SelectionStrategy::kDistance:
      return "distance";
    case SelectionStrategy::kRssi:
      return "rssi";
  }
  return "?";
}

Result<SelectionStrategy> ParseSelectionStrategy(std::string_view name) {
  for (SelectionStrategy strategy :
       {SelectionStrategy::kLastSeen, SelectionStrategy::kDistance, SelectionStrategy::kRssi}) {
    if (SelectionStrategyName(strategy) == name) return strategy;
  }
  return MakeError(ErrorCode::kInvalidArgument, "unknown strategy '" + std::string(name) +
                                                    "' (want last-seen, distance or rssi)");
}

Result<void> SelectionOptions::Validate() const {
  if (max_targets < 1 || max_targets > 64) {
    return MakeError(ErrorCode::kInvalidArgument, "max targets must be 1..64");
  }
  if (!(keep_alive_s >= 0.0 && keep_alive_s <= 3600.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "keep-alive must be 0..3600 s");
  }
  return Ok();
}

std::string_view ExclusionName(Exclusion reason) {
  switch (reason) {
    case Exclusion::kNeverHeard:
      return "never heard";
    case Exclusion::kExpired:
      return "not heard within the keep-alive window";
    case Exclusion::kNoBand:
      return "frequency outside the bands we range";
    case Exclusion::kDfs:
      return "DFS channel the initiator cannot range";
    case Exclusion::kNoMode:
      return "no ranging mode in common";
  }
  return "?";
}

std::optional<Exclusion> ExcludeReason(const ApRecord& record, const SelectionContext& context,
                                       const SelectionOptions& options) {
  const std::optional<double> last_seen = record.LastSeen();
  if (!last_seen) return Exclusion::kNeverHeard;
  if (context.now_s - *last_seen > options.keep_alive_s) return Exclusion::kExpired;
  if (!record.sub_band) return Exclusion::kNoBand;
  if (IsDfs(*record.sub_band) && !context.capabilities.can_range_dfs) return Exclusion::kDfs;
  if (!ChooseMode(record, context.capabilities)) return Exclusion::kNoMode;
  return std::nullopt;
}

std::optional<RangingMode> ChooseMode(const ApRecord& record,
                                      const RadioCapabilities& capabilities) {
  if (capabilities.two_sided && (record.ftm_responder || record.two_sided_answered)) {
    return RangingMode::kTwoSided;
  }
  if (capabilities.one_sided) return RangingMode::kOneSided;
  if (capabilities.two_sided) return RangingMode::kTwoSided;
  return std::nullopt;
}

std::vector<const ApRecord*> KeepOnePerApAndBand(std::vector<const ApRecord*> records) {
  auto better = [](const ApRecord* a, const ApRecord* b) {
    const double a_success = OrMinusInfinity(a->last_success_s);
    const double b_success = OrMinusInfinity(b->last_success_s);
    if (a_success != b_success) return a_success > b_success;
    const double a_seen = OrMinusInfinity(a->LastSeen()), b_seen = OrMinusInfinity(b->LastSeen());
    if (a_seen != b_seen) return a_seen > b_seen;
    return a->bssid < b->bssid;
  };
  std::map<std::pair<int, BandFamily>, const ApRecord*> best;
  for (const ApRecord* record : records) {
    if (!record->sub_band) continue;
    const auto key = std::make_pair(record->ap_index, FamilyOf(*record->sub_band));
    auto [it, inserted] = best.emplace(key, record);
    if (!inserted && better(record, it->second)) it->second = record;
  }
  std::vector<const ApRecord*> kept;
  kept.reserve(best.size());
  for (const auto& [key, record] : best) kept.push_back(record);
  return kept;
}

void RankCandidates(std::vector<const ApRecord*>& records, SelectionStrategy strategy,
                    const SelectionContext& context, const std::vector<SiteAp>& site_aps) {
  auto score = [&](const ApRecord* record) -> double {  // larger is better
    switch (strategy) {
      case SelectionStrategy::kLastSeen:
        return OrMinusInfinity(record->last_scan_s ? record->last_scan_s : record->LastSeen());
      case SelectionStrategy::kRssi:
        return record->last_scan_s ? record->scan_signal_dbm : -1e9;
      case SelectionStrategy::kDistance: {
        if (!context.position_m) return OrMinusInfinity(record->LastSeen());
        const Eigen::Vector2d ap = site_aps[record->ap_index].position.head<2>();
        return -(ap - *context.position_m).norm();
      }
    }
    return 0.0;
  };
  std::stable_sort(records.begin(), records.end(), [&](const ApRecord* a, const ApRecord* b) {
    const double score_a = score(a), score_b = score(b);
    if (score_a != score_b) return score_a > score_b;
    const double asked_a = OrMinusInfinity(a->last_request_s);
    const double asked_b = OrMinusInfinity(b->last_request_s);
    if (asked_a != asked_b) return asked_a < asked_b;
    return a->bssid < b->bssid;
  });
}

Selection SelectTargets(const ApTable& table, const std::vector<SiteAp>& site_aps,
                        const SelectionContext& context, const SelectionOptions& options) {
  Selection selection;
  std::vector<const ApRecord*> candidates;
  for (const ApRecord& record : table.records()) {
    if (auto reason = ExcludeReason(record, context, options)) {
      selection.excluded.emplace_back(record.bssid, *reason);
    } else {
      candidates.push_back(&record);
    }
  }
  candidates = KeepOnePerApAndBand(std::move(candidates));
  RankCandidates(candidates, options.strategy, context, site_aps);
  const size_t limit = static_cast<size_t>(
      std::max(0, std::min(options.max_targets, context.capabilities.max_peers)));
  if (candidates.size() > limit) candidates.resize(limit);
  for (const ApRecord* record : candidates) {
    RangeTarget target;
    target.bssid = record->bssid;
    target.freq_mhz = *record->freq_mhz;
    target.bw_mhz = record->bw_mhz;
    target.mode = *ChooseMode(*record, context.capabilities);
    selection.targets.push_back(target);
  }
  return selection;
}

}  // namespace rttloc::core
