#include "core/rssi_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/nelder_mead.h"

namespace rttloc::core {
namespace {

constexpr double kP0SearchLowDbm = -90.0, kP0SearchHighDbm = 10.0;
// The floor's points for the scans' joint likelihood, about 4 m apart: no place is more than 2.9 m
// from one, which changes the path loss to an AP 10 m away by at most 3.3 dB (n = 3), half the
// shadowing sd (tests/core/rssi_calibration_test.cpp compares the fit with a 1 m floor's).
constexpr double kFloorLatticeM = 4.0;
// log p(L | mu) is tabulated over L - mu in steps that divide the P0 grids' 0.5 dB, so that a P0
// step is a whole number of table steps.
constexpr double kTableStepDb = 0.05, kTableReachDb = 160.0;
constexpr double kInitStepDb = 0.5, kInitFineStepDb = 0.05;
// The floor's refits: a 0.5 dB grid 20 dB either side of the band's first P0, and about
// 70 scans of levels (a store's scan hears 40-45), several minutes, so that one start's place does
// not decide.
constexpr double kFloorGridStepDb = 0.5, kFloorGridReachDb = 20.0;
constexpr size_t kFloorGridSize =
    static_cast<size_t>(2.0 * kFloorGridReachDb / kFloorGridStepDb) + 1;
constexpr size_t kFloorWindowLevels = 3000;

}  // namespace

Result<void> RssiCalibrationOptions::Validate() const {
  if (init_samples < 5 || refit_every < 5 || window < refit_every) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "RSSI calibration wants >= 5 initial samples, >= 5 per refit and a window of "
                     "at least one refit");
  }
  if (!(prior_sd_db >= 0.0 && ap_prior_sd_db > 0.0 && min_sd_db >= 0.0 && max_step_db > 0.0 &&
        max_fix_accuracy_m > 0.0 && max_fix_age_s > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "RSSI calibration sds, step, fix accuracy and fix age must be positive");
  }
  return Ok();
}

RssiCalibrator::RssiCalibrator(const Site& site, const GridMap& map, const RssiModel& model,
                               const RssiCalibrationOptions& options,
                               const CrossingLossMap* crossing_loss)
    : model_(&model),
      crossing_loss_(crossing_loss != nullptr && crossing_loss->enabled() ? crossing_loss
                                                                          : nullptr),
      options_(options) {
  for (int level = 0; level < map.level_count(); ++level) {
    level_heights_.emplace_back(map.DeviceZ(level), map.LevelId(level));
  }
  for (const SiteAp& ap : site.aps) {
    ap_positions_m_.emplace_back(ap.position.x(), ap.position.y(),
                                 site.AbsoluteZ(ap.level, ap.position.z()));
  }
  floor_points_m_ = FreeFloorLattice(map, kFloorLatticeM);
  const size_t entries = static_cast<size_t>(2.0 * kTableReachDb / kTableStepDb) + 1;
  for (size_t i = 0; i < entries; ++i) {
    const double x = static_cast<double>(i) * kTableStepDb - kTableReachDb;
    log_density_.push_back(std::log(std::max(model.DensityAroundMean(x, 0.0), 1e-300)));
  }
}

std::optional<RssiCalibrator::P0InUse> RssiCalibrator::P0(int ap_index, BandFamily family) const {
  if (!options_.enabled) return P0InUse{model_->params().PriorP0(family), options_.prior_sd_db};
  auto ap = aps_.find({ap_index, family});
  if (ap != aps_.end()) return P0InUse{ap->second.learned.p0_dbm, ap->second.learned.sd_db};
  auto band = bands_.find(family);
  if (band == bands_.end() || !band->second.p0_dbm) return std::nullopt;
  return P0InUse{*band->second.p0_dbm, options_.ap_prior_sd_db};
}

const std::vector<double>& RssiCalibrator::FloorLossesFrom(int ap_index) {
  auto [it, inserted] = floor_losses_db_.try_emplace(ap_index);
  if (inserted) {
    for (const Eigen::Vector3d& point : floor_points_m_) {
      const double path_db =
          -RssiMeanDbm(0.0, model_->params().exponent, (point - ap_positions_m_[ap_index]).norm());
      it->second.push_back(path_db + CrossingLossDb(ap_index, point));
    }
  }
  return it->second;
}

double RssiCalibrator::CrossingLossDb(int ap_index, const Eigen::Vector3d& device_m) const {
  if (crossing_loss_ == nullptr || level_heights_.empty()) return 0.0;
  auto nearest = std::min_element(
      level_heights_.begin(), level_heights_.end(), [&](const auto& a, const auto& b) {
        return std::fabs(a.first - device_m.z()) < std::fabs(b.first - device_m.z());
      });
  return crossing_loss_->LossDb(ap_index, device_m.head<2>(), nearest->second);
}

std::vector<double> RssiCalibrator::ScanNll(std::span<const Sample> levels, double low_dbm,
                                            double step_db, size_t count) {
  const size_t points = floor_points_m_.size();
  std::vector<double> nll(count, 0.0);
  if (points == 0 || levels.empty()) return nll;
  scratch_.assign(points * count, 0.0);
  const long stride = std::lround(step_db / kTableStepDb);
  const long last = static_cast<long>(log_density_.size()) - 1;
  auto index = [&](double x_db) { return std::lround((x_db + kTableReachDb) / kTableStepDb); };
  for (const Sample& sample : levels) {
    const std::vector<double>& losses = FloorLossesFrom(sample.ap_index);
    for (size_t c = 0; c < points; ++c) {
      // At P0 = low + k step the mean is mu = P0 - loss: L - mu falls by a step.
      const long at_low = index(sample.level_dbm + losses[c] - low_dbm);
      double* row = &scratch_[c * count];
      for (size_t k = 0; k < count; ++k) {
        row[k] += log_density_[std::clamp(at_low - static_cast<long>(k) * stride, 0L, last)];
      }
    }
  }
  for (size_t k = 0; k < count; ++k) {
    double top = -std::numeric_limits<double>::infinity();
    for (size_t c = 0; c < points; ++c) top = std::max(top, scratch_[c * count + k]);
    double sum = 0.0;
    for (size_t c = 0; c < points; ++c) sum += std::exp(scratch_[c * count + k] - top);
    nll[k] = -(top + std::log(sum / static_cast<double>(points)));
  }
  return nll;
}

void RssiCalibrator::StartFloorLearning(BandState& band) {
  band.floor_nll.assign(kFloorGridSize, 0.0);
  band.floor_low_dbm = *band.p0_dbm - kFloorGridReachDb;
  band.floor_scans.clear();
  band.floor_levels = 0;
  band.since_floor_refit = 0;
}

void RssiCalibrator::AddScanToFloor(BandState& band, std::span<const Sample> levels) {
  FloorScan scan{ScanNll(levels, band.floor_low_dbm, kFloorGridStepDb, kFloorGridSize),
                 levels.size()};
  for (size_t k = 0; k < kFloorGridSize; ++k) band.floor_nll[k] += scan.nll[k];
  band.floor_levels += scan.levels;
  band.floor_scans.push_back(std::move(scan));
  while (band.floor_levels > kFloorWindowLevels && band.floor_scans.size() > 1) {
    const FloorScan& dropped = band.floor_scans.front();
    for (size_t k = 0; k < kFloorGridSize; ++k) band.floor_nll[k] -= dropped.nll[k];
    band.floor_levels -= dropped.levels;
    band.floor_scans.pop_front();
  }
}

// The scans' joint likelihood over the window at the grid's P0s; the common P0 steps towards its
// maximum by at most `max_step_db`.
void RssiCalibrator::RefitFromFloor(BandState& band) {
  const size_t best = static_cast<size_t>(
      std::min_element(band.floor_nll.begin(), band.floor_nll.end()) - band.floor_nll.begin());
  const double best_dbm = band.floor_low_dbm + static_cast<double>(best) * kFloorGridStepDb;
  *band.p0_dbm += std::clamp(best_dbm - *band.p0_dbm, -options_.max_step_db, options_.max_step_db);
  band.n += band.since_floor_refit;
  band.since_floor_refit = 0;
}

void RssiCalibrator::Initialise(BandFamily family, BandState& band) {
  size_t with_fix = 0;
  for (const Sample& sample : band.samples) with_fix += sample.distance_m >= 0.0;
  const RssiModel& model = *model_;
  // The samples' scans, as runs of one scan number.
  std::vector<std::span<const Sample>> scans;
  for (size_t begin = 0, end = 0; begin < band.samples.size(); begin = end) {
    while (end < band.samples.size() && band.samples[end].scan == band.samples[begin].scan) ++end;
    scans.emplace_back(band.samples.data() + begin, end - begin);
  }
  double p0 = 0.0;
  if (2 * with_fix >= band.samples.size()) {
    p0 = MinimizeScan(
        [&](double p) {
          double total = 0.0;
          for (const Sample& sample : band.samples) {
            if (sample.distance_m >= 0.0)
              total -= std::log(model.Density(sample.level_dbm, sample.distance_m, p));
          }
          return total;
        },
        kP0SearchLowDbm, kP0SearchHighDbm, 0.5);
  } else {
    // A 0.5 dB grid over the whole search range, then a 0.05 dB one around its best.
    auto best_on_grid = [&](double low_dbm, double step_db, size_t count) {
      std::vector<double> total(count, 0.0);
      for (std::span<const Sample> scan : scans) {
        const std::vector<double> nll = ScanNll(scan, low_dbm, step_db, count);
        for (size_t k = 0; k < count; ++k) total[k] += nll[k];
      }
      const size_t best =
          static_cast<size_t>(std::min_element(total.begin(), total.end()) - total.begin());
      return low_dbm + static_cast<double>(best) * step_db;
    };
    const double coarse =
        best_on_grid(kP0SearchLowDbm, kInitStepDb,
                     static_cast<size_t>((kP0SearchHighDbm - kP0SearchLowDbm) / kInitStepDb) + 1);
    p0 = best_on_grid(coarse - kInitStepDb, kInitFineStepDb,
                      static_cast<size_t>(2.0 * kInitStepDb / kInitFineStepDb) + 1);
  }
  band.p0_dbm = p0;
  band.n = band.samples.size();
  if (2 * with_fix < band.samples.size()) {
    StartFloorLearning(band);
    for (std::span<const Sample> scan : scans) AddScanToFloor(band, scan);
  }
  // The APs' own learning starts from the common P0 with the samples that have distances.
  for (const Sample& sample : band.samples) {
    if (sample.distance_m < 0.0) continue;
    ApState& state = aps_[{sample.ap_index, family}];
    if (state.learned.ap_index < 0) {
      state.learned = {sample.ap_index, family, p0, options_.ap_prior_sd_db, 0};
    }
    state.samples.push_back(sample);
  }
  band.samples.clear();
}

void RssiCalibrator::Refit(ApState& state, double band_p0_dbm) {
  const RssiModel& model = *model_;
  const double prior_sd = options_.ap_prior_sd_db;
  auto nlp = [&](double p) {
    double total = 0.5 * (p - band_p0_dbm) * (p - band_p0_dbm) / (prior_sd * prior_sd);
    for (const Sample& sample : state.samples) {
      total -= std::log(model.Density(sample.level_dbm, sample.distance_m, p));
    }
    return total;
  };
  const double current = state.learned.p0_dbm;
  const double reach = std::max(10.0, 4.0 * options_.max_step_db);
  const double best = MinimizeScan(nlp, current - reach, current + reach, 0.25);
  double step = std::clamp(best - current, -options_.max_step_db, options_.max_step_db);
  // However the fixes mislead, an AP stays within three prior sds of its band's common P0.
  const double bound = 3.0 * prior_sd;
  step = std::clamp(current + step, band_p0_dbm - bound, band_p0_dbm + bound) - current;
  state.learned.p0_dbm = current + step;
  state.learned.sd_db =
      std::max(options_.min_sd_db, std::min(state.learned.sd_db, 3.0 * std::fabs(step) + 0.5));
  state.learned.n += state.since_refit;
  state.since_refit = 0;
}

void RssiCalibrator::Observe(double t_s, const std::vector<RssiLevel>& levels,
                             const std::optional<PriorFix>& prior) {
  if (!options_.enabled) return;
  const bool confident = prior && prior->accuracy_m <= options_.max_fix_accuracy_m &&
                         t_s - prior->t_s <= options_.max_fix_age_s;
  const size_t scan = scans_++;
  std::map<BandFamily, std::vector<Sample>> floor_levels;  // this scan's, without a confident fix
  for (const RssiLevel& level : levels) {
    double distance_m = -1.0;
    if (confident) {
      const Eigen::Vector3d device(prior->position_m.x(), prior->position_m.y(), prior->z_m);
      distance_m = (ap_positions_m_[level.ap_index] - device).norm();
      if (crossing_loss_ != nullptr) {
        // The model's mean level there, as a distance: walls and obstacles folded in.
        distance_m *= std::pow(
            10.0, CrossingLossDb(level.ap_index, device) / (10.0 * model_->params().exponent));
      }
    }
    const Sample sample{level.ap_index, level.level_dbm, distance_m, scan};
    BandState& band = bands_[level.family];
    if (!band.p0_dbm) {
      band.samples.push_back(sample);
      continue;
    }
    if (!confident) {
      // Initialised from fixes, the band learns from fixes only.
      if (!band.floor_nll.empty()) floor_levels[level.family].push_back(sample);
      continue;
    }
    ApState& state = aps_[{level.ap_index, level.family}];
    if (state.learned.ap_index < 0) {
      state.learned = {level.ap_index, level.family, *band.p0_dbm, options_.ap_prior_sd_db, 0};
    }
    state.samples.push_back(sample);
    while (state.samples.size() > options_.window) state.samples.pop_front();
    if (++state.since_refit >= options_.refit_every) Refit(state, *band.p0_dbm);
  }
  // A band is fitted, and learns from the floor, a whole scan at a time.
  for (auto& [family, band] : bands_) {
    if (!band.p0_dbm && band.samples.size() >= options_.init_samples) Initialise(family, band);
  }
  for (const auto& [family, scan_levels] : floor_levels) {
    BandState& band = bands_[family];
    AddScanToFloor(band, scan_levels);
    band.since_floor_refit += scan_levels.size();
    if (band.since_floor_refit >= options_.init_samples) RefitFromFloor(band);
  }
}

std::vector<LearnedP0> RssiCalibrator::Learned() const {
  std::vector<LearnedP0> learned;
  for (const auto& [family, band] : bands_) {
    if (band.p0_dbm) learned.push_back({-1, family, *band.p0_dbm, options_.ap_prior_sd_db, band.n});
  }
  for (const auto& [key, state] : aps_) learned.push_back(state.learned);
  return learned;
}

void RssiCalibrator::Restore(const std::vector<LearnedP0>& p0s) {
  if (!options_.enabled) return;
  for (const LearnedP0& p0 : p0s) {
    if (p0.ap_index >= static_cast<int>(ap_positions_m_.size())) continue;
    if (p0.ap_index < 0) {
      BandState& band = bands_[p0.family];
      band.p0_dbm = p0.p0_dbm;
      band.n = p0.n;
      band.samples.clear();
      // It goes on learning from the levels that come without confident fixes.
      StartFloorLearning(band);
      continue;
    }
    ApState& state = aps_[{p0.ap_index, p0.family}];
    state.learned = p0;
    state.samples.clear();
    state.since_refit = 0;
  }
}

}  // namespace rttloc::core
