#include "core/pipeline.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace rttloc::core {

std::string_view PositionMethodName(PositionMethod method) {
  switch (method) {
    case PositionMethod::kGrid:
      return "grid";
    case PositionMethod::kWls:
      return "wls";
    case PositionMethod::kLs:
      return "ls";
    case PositionMethod::kNearest:
      return "nearest";
  }
  return "?";
}

Result<PositionMethod> ParsePositionMethod(std::string_view name) {
  for (PositionMethod method : {PositionMethod::kGrid, PositionMethod::kWls, PositionMethod::kLs,
                                PositionMethod::kNearest}) {
    if (PositionMethodName(method) == name) return method;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown method '" + std::string(name) + "' (want grid, wls, ls or nearest)");
}

std::string_view RssiUseName(RssiUse use) {
  switch (use) {
    case RssiUse::kOff:
      return "off";
    case RssiUse::kUnanswered:
      return "unanswered";
    case RssiUse::kAll:
      return "all";
  }
  return "?";
}

Result<RssiUse> ParseRssiUse(std::string_view name) {
  for (RssiUse use : {RssiUse::kOff, RssiUse::kUnanswered, RssiUse::kAll}) {
    if (RssiUseName(use) == name) return use;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "unknown RSSI use '" + std::string(name) + "' (want off, unanswered or all)");
}

std::string_view FtmUseName(FtmUse use) {
  switch (use) {
    case FtmUse::kYes:
      return "yes";
    case FtmUse::kNo:
      return "no";
    case FtmUse::kAuto:
      return "auto";
  }
  return "?";
}

Result<FtmUse> ParseFtmUse(std::string_view name) {
  for (FtmUse use : {FtmUse::kYes, FtmUse::kNo, FtmUse::kAuto}) {
    if (FtmUseName(use) == name) return use;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "'" + std::string(name) + "' is not yes, no or auto");
}

Result<void> RssiOptions::Validate() const {
  RTTLOC_RETURN_IF_ERROR(model.Validate());
  RTTLOC_RETURN_IF_ERROR(calibration.Validate());
  RTTLOC_RETURN_IF_ERROR(crossing.Validate());
  if (!(max_age_s > 0.0) || !(answered_within_s >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "RSSI maximum age must be positive and the answered window not negative");
  }
  if (!(alone_evidence_exponent > 0.0 && alone_evidence_exponent <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "the RSSI evidence exponent must be in (0, 1]");
  }
  return Ok();
}

Result<void> PipelineOptions::Validate() const {
  RTTLOC_RETURN_IF_ERROR(grid.Validate());
  RTTLOC_RETURN_IF_ERROR(motion.Validate());
  RTTLOC_RETURN_IF_ERROR(selection.Validate());
  RTTLOC_RETURN_IF_ERROR(one_sided.Validate());
  RTTLOC_RETURN_IF_ERROR(two_sided.Validate());
  RTTLOC_RETURN_IF_ERROR(self_calibration.Validate());
  RTTLOC_RETURN_IF_ERROR(rssi.Validate());
  if (ftm == FtmUse::kNo && method != PositionMethod::kGrid && method != PositionMethod::kNearest) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "without FTM only the grid and nearest methods can position");
  }
  if (ftm == FtmUse::kNo && method == PositionMethod::kGrid && rssi.use == RssiUse::kOff) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "without FTM the grid needs RSSI (RSSI use must not be off)");
  }
  if (!(rate_step_m >= 0.01 && rate_step_m <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "rate vector step must be 0.01..1 m");
  }
  if (!(evidence_exponent > 0.0 && evidence_exponent <= 1.0) ||
      !(two_sided_evidence_exponent > 0.0 && two_sided_evidence_exponent <= 1.0) ||
      !(still_evidence_exponent > 0.0 && still_evidence_exponent <= 1.0) ||
      !(two_sided_still_evidence_exponent > 0.0 && two_sided_still_evidence_exponent <= 1.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "evidence exponents must be in (0, 1]");
  }
  if (burst_size < 1 || burst_size > 31) {
    return MakeError(ErrorCode::kInvalidArgument, "burst size must be 1..31");
  }
  return Ok();
}

Result<std::unique_ptr<Pipeline>> Pipeline::Create(const Site& site,
                                                   const PipelineOptions& options) {
  RTTLOC_RETURN_IF_ERROR(options.Validate());
  RTTLOC_ASSIGN_OR_RETURN(GridMap map, GridMap::Build(site, options.grid));
  return std::unique_ptr<Pipeline>(new Pipeline(site, options, std::move(map)));
}

Pipeline::Pipeline(const Site& site, const PipelineOptions& options, GridMap map)
    : site_(site),
      options_(options),
      ftm_active_(options.ftm != FtmUse::kNo),
      map_(std::move(map)),
      posterior_(map_),
      transition_(map_, options.motion),
      one_sided_(options.one_sided),
      two_sided_(options.two_sided),
      calibrator_(site_, map_, options.self_calibration, one_sided_, two_sided_),
      rssi_model_(options.rssi.model),
      crossing_loss_(site_, map_, options.rssi.crossing, options.rssi.model.exponent),
      rssi_calibrator_(site_, map_, rssi_model_, options.rssi.calibration, &crossing_loss_),
      aps_(site_) {
  multilateration_ = OptionsForSite(
      site_, site_.floors.front().level, options.grid.device_height_m,
      options.method == PositionMethod::kLs ? RobustLoss::kNone : RobustLoss::kHuber);
}

void Pipeline::SetRadioCanRange(bool can_range) {
  if (options_.ftm != FtmUse::kAuto) return;
  // Only the grid with RSSI, and the nearest-AP baseline, position from scan levels.
  const bool levels_can_position =
      options_.method == PositionMethod::kNearest ||
      (options_.method == PositionMethod::kGrid && options_.rssi.use != RssiUse::kOff);
  ftm_active_ = can_range || !levels_can_position;
}

void Pipeline::ForgetLearned() {
  calibrator_ = SelfCalibrator(site_, map_, options_.self_calibration, one_sided_, two_sided_);
  rssi_calibrator_ =
      RssiCalibrator(site_, map_, rssi_model_, options_.rssi.calibration, &crossing_loss_);
}

size_t Pipeline::RestoreLearned(const DeviceOffsets& stored) {
  RestoreOffsets(stored.offsets);
  const std::vector<LearnedP0> p0s = RestorableP0s(site_, stored.rssi_p0);
  RestoreRssiP0s(p0s);
  return p0s.size();
}

DeviceOffsets Pipeline::Learned(const std::string& device, uint64_t written_usec) const {
  return {device, written_usec, PersistableOffsets(Offsets()), StoreP0s(site_, RssiP0s())};
}

std::optional<Fix> Pipeline::OnScan(const ScanEvent& event) {
  aps_.OnScan(event);
  // One level per (AP, band family): the mean of its fresh BSSIDs' (one radio, one channel).
  struct Sum {
    double level_dbm = 0.0;
    int count = 0;
    double seen_s = 0.0;
    MacAddress bssid;
  };
  std::map<std::pair<int, BandFamily>, Sum> sums;
  for (size_t i = 0; i < event.bss.size(); ++i) {
    const ScanBss& bss = event.bss[i];
    const ApRecord* record = aps_.Find(bss.bssid);
    const std::optional<SubBand> band = SubBandFromFrequency(bss.freq_mhz);
    if (record == nullptr || !band) continue;
    const double seen_s = i < event.seen_s.size() ? event.seen_s[i] : event.t_s;
    auto [it, inserted] = level_seen_s_.try_emplace(bss.bssid, seen_s);
    if ((!inserted && seen_s <= it->second) || event.t_s - seen_s > options_.rssi.max_age_s) {
      ++counters_.rssi_stale;
      continue;
    }
    it->second = seen_s;
    Sum& sum = sums[{record->ap_index, FamilyOf(*band)}];
    sum.level_dbm += bss.signal_dbm;
    sum.seen_s = std::max(sum.seen_s, seen_s);
    if (sum.count++ == 0) sum.bssid = bss.bssid;
  }
  for (const auto& entry : sums) {
    const std::pair<int, BandFamily>& key = entry.first;  // clang 14: no binding in a lambda
    const Sum& sum = entry.second;
    const RssiLevel level{key.first, key.second, sum.level_dbm / sum.count};
    std::erase_if(pending_levels_, [&](const PendingLevel& pending) {
      return pending.level.ap_index == key.first && pending.level.family == key.second;
    });
    pending_levels_.push_back({level, sum.seen_s, sum.bssid});
  }
  if (ftm_active_) return std::nullopt;
  // Without FTM the scan is the epoch.
  const double dt_s = last_time_s_ ? std::max(0.0, event.t_s - *last_time_s_) : 0.0;
  last_time_s_ = std::max(event.t_s, last_time_s_.value_or(event.t_s));
  rates_.clear();
  still_powers_.clear();
  observations_.clear();
  std::optional<Fix> fix = FinishEpoch(event.t_s, dt_s, {}, 0.0);
  if (fix) last_fix_ = fix;
  return fix;
}

RangeRequest Pipeline::NextRequest(double now_s, const RadioCapabilities& capabilities) {
  if (!ftm_active_) return {};
  SelectionContext context;
  context.now_s = now_s;
  context.capabilities = capabilities;
  if (last_fix_) context.position_m = last_fix_->position_m;
  Selection selection = SelectTargets(aps_, site_.aps, context, options_.selection);
  RangeRequest request;
  request.targets = std::move(selection.targets);
  request.burst_size = options_.burst_size;
  aps_.OnRequest(request, now_s);
  return request;
}

std::optional<double> Pipeline::OffsetFor(const MacAddress& bssid, int freq_mhz,
                                          RangingMode mode) const {
  const auto in_use = OffsetInUseFor(bssid, freq_mhz, mode);
  if (!in_use) return std::nullopt;
  return in_use->offset_m;
}

std::optional<SelfCalibrator::OffsetInUse> Pipeline::OffsetInUseFor(const MacAddress& bssid,
                                                                    int freq_mhz,
                                                                    RangingMode mode) const {
  const std::optional<SubBand> band = SubBandFromFrequency(freq_mhz);
  if (!band) {
    if (mode == RangingMode::kTwoSided) return SelfCalibrator::OffsetInUse{0.0, 1.0};
    return std::nullopt;
  }
  return calibrator_.Offset({bssid.oui(), *band, mode});
}

double Pipeline::MaxDistanceTo(const Eigen::Vector3d& ap_m) const {
  const Eigen::Vector2d low = map_.origin();
  const Eigen::Vector2d high = low + map_.cell_m() * Eigen::Vector2d(map_.nx(), map_.ny());
  const double dx = std::max(std::fabs(ap_m.x() - low.x()), std::fabs(ap_m.x() - high.x()));
  const double dy = std::max(std::fabs(ap_m.y() - low.y()), std::fabs(ap_m.y() - high.y()));
  double dz = 0.0;
  for (int level = 0; level < map_.level_count(); ++level) {
    dz = std::max(dz, std::fabs(ap_m.z() - map_.DeviceZ(level)));
  }
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

Eigen::Vector3d Pipeline::ApPosition(const ApRecord& record) const {
  const SiteAp& ap = site_.aps[record.ap_index];
  return {ap.position.x(), ap.position.y(), site_.AbsoluteZ(ap.level, ap.position.z())};
}

std::optional<Fix> Pipeline::OnRange(const RangeEvent& event) {
  // Late events (t before the last one) are applied without going back in time.
  const double dt_s = last_time_s_ ? std::max(0.0, event.t_s - *last_time_s_) : 0.0;
  last_time_s_ = std::max(event.t_s, last_time_s_.value_or(event.t_s));

  rates_.clear();
  still_powers_.clear();
  observations_.clear();
  observed_.clear();
  std::vector<MacAddress> used;
  // The least place doubt of the offsets behind the ranges used: the best-placed key anchors.
  double place_doubt_m = 0.0;
  for (const RangeResult& result : event.results) {
    ++counters_.results;
    const ApRecord* record = aps_.Find(result.bssid);
    if (record == nullptr) {
      ++counters_.not_in_site;
      continue;
    }
    const auto in_use = OffsetInUseFor(result.bssid, result.freq_mhz, result.mode);
    const std::optional<double> offset =
        in_use ? std::optional<double>(in_use->offset_m) : std::nullopt;
    aps_.OnResult(result, event.t_s, offset);
    if (result.status != RangeStatus::kSuccess) {
      ++counters_.failures;
      continue;
    }
    if (const auto band = SubBandFromFrequency(result.freq_mhz)) {
      observed_.push_back(
          {{result.bssid.oui(), *band, result.mode}, record->ap_index, result.dist_m});
    }
    if (!offset) {
      ++counters_.no_offset;
      continue;
    }
    const Eigen::Vector3d ap_m = ApPosition(*record);
    const double corrected_m = result.dist_m - *offset;
    if (options_.method == PositionMethod::kGrid) {
      const bool one_sided = result.mode == RangingMode::kOneSided;
      const ObservationModel& model =
          one_sided ? static_cast<const ObservationModel&>(one_sided_) : two_sided_;
      rates_.push_back(BuildRateVector(
          model, corrected_m, ap_m, MaxDistanceTo(ap_m), options_.rate_step_m,
          one_sided ? options_.evidence_exponent : options_.two_sided_evidence_exponent,
          in_use->sd_m));
      still_powers_.push_back(one_sided ? StillPower() : TwoSidedStillPower());
    } else {
      // Weights as a user would set them: the reported spread, floored at what the mode can do
      // (one-sided: the paper's sigma at that range).
      const double floor_m = result.mode == RangingMode::kOneSided
                                 ? OneSidedSigma(options_.one_sided, corrected_m)
                                 : 0.5;
      observations_.push_back(
          {ap_m, corrected_m, std::max(floor_m, result.dist_sd_m.value_or(0.0))});
    }
    used.push_back(result.bssid);
    place_doubt_m =
        used.size() == 1 ? in_use->place_doubt_m : std::min(place_doubt_m, in_use->place_doubt_m);
    ++counters_.used;
    last_range_used_s_ = event.t_s;
  }
  calibrator_.Observe(event.t_s, observed_, LastPriorFix());
  std::optional<Fix> fix = FinishEpoch(event.t_s, dt_s, std::move(used), place_doubt_m);
  if (!fix) return std::nullopt;
  last_fix_ = fix;
  return fix;
}

std::optional<PriorFix> Pipeline::LastPriorFix() const {
  if (!last_fix_) return std::nullopt;
  return PriorFix{last_fix_->t_s, last_fix_->position_m, last_fix_->z_m,
                  last_fix_->estimate.accuracy_m};
}

std::optional<Fix> Pipeline::FinishEpoch(double t_s, double dt_s, std::vector<MacAddress> used,
                                         double place_doubt_m) {
  std::vector<RssiLevel> levels;
  const RssiOptions& rssi = options_.rssi;
  levels_alone_ =
      !ftm_active_ || !last_range_used_s_ || t_s - *last_range_used_s_ > rssi.answered_within_s;
  const bool rssi_in_grid =
      options_.method == PositionMethod::kGrid && (rssi.use != RssiUse::kOff || !ftm_active_);
  for (const PendingLevel& pending : pending_levels_) {
    if (t_s - pending.seen_s > rssi.max_age_s) continue;
    levels.push_back(pending.level);
    if (!rssi_in_grid) continue;
    if (ftm_active_ && rssi.use == RssiUse::kUnanswered) {
      // An AP that answers FTM gives far better evidence; its level would mostly repeat it. An
      // answer whose offset is not known yet (a one-sided key still initialising) gives none.
      bool answered = false;
      for (const ApRecord& record : aps_.records()) {
        answered |= record.ap_index == pending.level.ap_index && record.last_success_s &&
                    record.offset_m && t_s - *record.last_success_s <= rssi.answered_within_s;
      }
      if (answered) continue;
    }
    const auto p0 = rssi_calibrator_.P0(pending.level.ap_index, pending.level.family);
    if (!p0) continue;  // the band's P0 is still being collected for
    const SiteAp& ap = site_.aps[pending.level.ap_index];
    const Eigen::Vector3d ap_m(ap.position.x(), ap.position.y(),
                               site_.AbsoluteZ(ap.level, ap.position.z()));
    const CellScale* cells =
        crossing_loss_.enabled() ? &crossing_loss_.CellsOf(pending.level.ap_index) : nullptr;
    rates_.push_back(BuildRssiRateVector(
        rssi_model_, pending.level.level_dbm, p0->p0_dbm, p0->sd_db, ap_m,
        MaxDistanceTo(ap_m) * (cells != nullptr ? cells->max_factor : 1.0), options_.rate_step_m,
        levels_alone_ ? rssi.alone_evidence_exponent : options_.evidence_exponent));
    rates_.back().cell_scale = cells;
    still_powers_.push_back(levels_alone_ ? 1.0 : StillPower());
    // Under Use=all the BSSID may be in the list already, for its range.
    if (std::find(used.begin(), used.end(), pending.bssid) == used.end()) {
      used.push_back(pending.bssid);
    }
    ++counters_.rssi_used;
  }
  pending_levels_.clear();
  if (rssi.use != RssiUse::kOff || !ftm_active_) {
    rssi_calibrator_.Observe(t_s, levels, LastPriorFix());
  }
  std::optional<Fix> fix;
  switch (options_.method) {
    case PositionMethod::kGrid:
      fix = GridFix(t_s, dt_s);
      break;
    case PositionMethod::kNearest:
      fix = NearestFixAt(t_s);
      break;
    default:
      fix = MultilaterationFixAt(t_s);
  }
  if (!fix) return std::nullopt;
  fix->used = std::move(used);
  // Offsets learned from fixes at few places carry those fixes' errors, which the filter's own
  // radius cannot see: the fix is no surer than they are. Learning goes on reading the filter's
  // own radius (LastPriorFix), which this floor would otherwise hold at the gate.
  fix->accuracy_m = std::max(fix->accuracy_m, place_doubt_m);
  return fix;
}

std::optional<Fix> Pipeline::NearestFixAt(double t_s) {
  const ApRecord* loudest = nullptr;
  for (const ApRecord& record : aps_.records()) {
    if (!record.last_scan_s || t_s - *record.last_scan_s > options_.rssi.max_age_s) continue;
    if (loudest == nullptr || record.scan_signal_dbm > loudest->scan_signal_dbm) loudest = &record;
  }
  if (loudest == nullptr) return std::nullopt;
  const SiteAp& ap = site_.aps[loudest->ap_index];
  Fix fix;
  fix.t_s = t_s;
  fix.position_m = ap.position.head<2>();
  fix.level = ap.level;
  fix.z_m = map_.DeviceZ(std::max(0, map_.LevelIndex(ap.level)));
  // Half the distance to the nearest other AP: the cell of the AP's Voronoi diagram, roughly.
  double nearest_m = 0.0;
  for (const SiteAp& other : site_.aps) {
    if (&other == &ap || other.level != ap.level) continue;
    const double d = (other.position.head<2>() - ap.position.head<2>()).norm();
    if (d > 0.0 && (nearest_m == 0.0 || d < nearest_m)) nearest_m = d;
  }
  fix.accuracy_m = std::max(0.5 * nearest_m, 1.0);
  fix.estimate.mean_m = fix.estimate.mode_m = fix.position_m;
  fix.estimate.level = fix.level;
  fix.estimate.z_m = fix.z_m;
  fix.estimate.accuracy_m = fix.accuracy_m;
  return fix;
}

double Pipeline::WalkingSpeed(double t_s) const {
  const MotionOptions& motion = options_.motion;
  if (!motion.adaptive_speed || track_.empty()) return motion.speed_mps;
  const auto& [oldest_t, oldest] = track_.front();
  const auto& newest = track_.back().second;
  // Until a whole window has passed the filter may still be converging: allow full speed.
  if (t_s - oldest_t < 0.5 * motion.speed_window_s) return motion.speed_mps;
  const double moved_mps = (newest - oldest).norm() / (t_s - oldest_t);
  return std::clamp(motion.adaptive_margin * moved_mps, motion.min_speed_mps, motion.speed_mps);
}

std::optional<Fix> Pipeline::GridFix(double t_s, double dt_s) {
  const double speed_mps = WalkingSpeed(t_s);
  const bool still = options_.motion.adaptive_speed && speed_mps <= options_.motion.min_speed_mps &&
                     (StillPower() < 1.0 || TwoSidedStillPower() < 1.0);
  if (!still) {
    still_posterior_.reset();
  } else if (still_posterior_) {
    transition_.Predict(*still_posterior_, dt_s, speed_mps);
  }
  transition_.Predict(posterior_, dt_s, speed_mps);
  // Standing still begins from what the walk knew, when the first evidence the still model tempers
  // more comes (until then the two would be the same: two-sided ranges alone, say).
  if (still && !still_posterior_ &&
      std::any_of(still_powers_.begin(), still_powers_.end(), [](double p) { return p != 1.0; })) {
    still_posterior_ = posterior_;
  }
  if (rates_.empty()) return std::nullopt;
  const GridPosterior::UpdateStats stats = posterior_.Update(rates_);
  if (stats.reset) {
    ++counters_.posterior_resets;
    still_posterior_.reset();  // the walk starts again from uniform, and so does standing still
  }
  Fix fix;
  fix.t_s = t_s;
  fix.estimate = estimator_.Compute(posterior_);
  fix.position_m =
      options_.point == EstimatePoint::kMean ? fix.estimate.mean_m : fix.estimate.mode_m;
  fix.z_m = fix.estimate.z_m;
  fix.level = fix.estimate.level;
  fix.accuracy_m = fix.estimate.accuracy_m;
  if (levels_alone_) {
    // Shadowing belongs to the place, but each scan's levels enter as new evidence, so from levels
    // alone the posterior narrows faster than its error falls. Repeated scans cannot average out
    // a place's shadowing: the radius is never smaller than this scan's levels alone give.
    if (!scan_alone_) scan_alone_.emplace(map_);
    scan_alone_->ResetUniform();
    scan_alone_->Update(rates_);
    fix.accuracy_m = std::max(fix.accuracy_m, estimator_.Compute(*scan_alone_).accuracy_m);
    fix.estimate.accuracy_m = fix.accuracy_m;
  }
  if (still_posterior_) {
    // Ranges from one place repeat its error: the radius is never smaller than the still model's,
    // whose evidence is tempered by still_evidence_exponent (one-sided ranges, levels) and
    // two_sided_still_evidence_exponent (docs/models.md section 3).
    // This epoch's other updates are done, so its rate vectors are tempered in place.
    for (size_t i = 0; i < rates_.size(); ++i) {
      if (still_powers_[i] != 1.0) ScaleToPeak(rates_[i], still_powers_[i]);
    }
    still_posterior_->Update(rates_);
    fix.accuracy_m = std::max(fix.accuracy_m, estimator_.Compute(*still_posterior_).accuracy_m);
    fix.estimate.accuracy_m = fix.accuracy_m;
  }
  track_.emplace_back(t_s, fix.estimate.mean_m);
  while (track_.size() > 1 && t_s - track_.front().first > options_.motion.speed_window_s) {
    track_.pop_front();
  }
  return fix;
}

std::optional<Fix> Pipeline::MultilaterationFixAt(double t_s) {
  std::optional<Eigen::Vector2d> guess;
  if (last_fix_) guess = last_fix_->position_m;
  auto solved = Multilaterate(observations_, guess, multilateration_);
  if (!solved) return std::nullopt;  // fewer than 3 ranges, or degenerate geometry
  Fix fix;
  fix.t_s = t_s;
  fix.position_m = solved->position_m;
  fix.level = site_.floors.front().level;
  fix.z_m = multilateration_.device_z_m;
  // 68% radius of an isotropic 2-D Gaussian with the covariance's mean variance: 1.51 sigma.
  fix.accuracy_m = 1.51 * std::sqrt(std::max(0.0, solved->covariance_m2.trace() / 2.0));
  fix.estimate.mean_m = fix.estimate.mode_m = fix.position_m;
  fix.estimate.covariance_m2 = solved->covariance_m2;
  fix.estimate.level = fix.level;
  fix.estimate.z_m = fix.z_m;
  fix.estimate.accuracy_m = fix.accuracy_m;
  return fix;
}

}  // namespace rttloc::core
