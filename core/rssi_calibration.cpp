#include "core/rssi_calibration.h"

#include <algorithm>
#include <cmath>

#include "core/nelder_mead.h"

namespace rttloc::core {
namespace {

constexpr double kDistanceBinM = 1.0;
constexpr double kP0SearchLowDbm = -90.0, kP0SearchHighDbm = 10.0;
// The floor mixture's refits: a 0.5 dB grid 20 dB either side of the band's first P0, and about
// 70 scans of levels (a store's scan hears 40-45), several minutes, so that one start's place does
// not decide.
constexpr double kFloorGridStepDb = 0.5, kFloorGridReachDb = 20.0;
constexpr size_t kFloorGridSize =
    static_cast<size_t>(2.0 * kFloorGridReachDb / kFloorGridStepDb) + 1;
constexpr size_t kFloorWindowLevels = 3000;

// P(N(mean, sd^2) >= threshold).
double Above(double threshold, double mean, double sd) {
  return 0.5 * std::erfc((threshold - mean) / (sd * std::sqrt(2.0)));
}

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
                               const RssiCalibrationOptions& options)
    : model_(&model), map_(&map), options_(options) {
  for (const SiteAp& ap : site.aps) {
    ap_positions_m_.emplace_back(ap.position.x(), ap.position.y(),
                                 site.AbsoluteZ(ap.level, ap.position.z()));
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

const std::vector<double>& RssiCalibrator::DistanceWeights(int ap_index) {
  auto [it, inserted] = weights_.try_emplace(ap_index);
  if (!inserted) return it->second;
  std::vector<double>& weights = it->second;
  weights = FreeCellDistanceHistogram(*map_, ap_positions_m_[ap_index], kDistanceBinM);
  double total = 0.0;
  for (double w : weights) total += w;
  for (double& w : weights) w /= std::max(total, 1.0);
  return weights;
}

const RssiCalibrator::ApFloor& RssiCalibrator::FloorOf(int ap_index) {
  auto [it, inserted] = floors_.try_emplace(ap_index);
  if (!inserted) return it->second;
  ApFloor& floor = it->second;
  const std::vector<double>& ws = DistanceWeights(ap_index);
  for (size_t b = 0; b < ws.size(); ++b) {
    if (ws[b] <= 0.0) continue;
    floor.loss_db.push_back(-RssiMeanDbm(0.0, model_->params().exponent,
                                         (static_cast<double>(b) + 0.5) * kDistanceBinM));
    floor.weight.push_back(ws[b]);
  }
  return floor;
}

void RssiCalibrator::StartFloorLearning(BandState& band) {
  band.floor_nll.assign(kFloorGridSize, 0.0);
  band.floor_low_dbm = *band.p0_dbm - kFloorGridReachDb;
  band.floor_window.clear();
  band.floor_levels_of_ap.clear();
  band.weakest_dbm = 0.0;
  band.since_floor_refit = 0;
}

void RssiCalibrator::AddToFloor(BandState& band, const Sample& sample, double sign) {
  const ApFloor& floor = FloorOf(sample.ap_index);
  for (size_t k = 0; k < kFloorGridSize; ++k) {
    const double p = band.floor_low_dbm + static_cast<double>(k) * kFloorGridStepDb;
    double density = 0.0;
    for (size_t b = 0; b < floor.weight.size(); ++b) {
      density +=
          floor.weight[b] * model_->DensityAroundMean(sample.level_dbm, p - floor.loss_db[b]);
    }
    band.floor_nll[k] -= sign * std::log(std::max(density, 1e-300));
  }
  size_t& count = band.floor_levels_of_ap[sample.ap_index];
  count = sign > 0 ? count + 1 : count - 1;
  if (sign > 0) {
    band.floor_window.push_back(sample);
    band.weakest_dbm = std::min(band.weakest_dbm, sample.level_dbm);
  }
}

// The marginal likelihood of Initialise's floor branch over the window, censoring included, at
// the grid's P0s; the common P0 steps towards its maximum by at most `max_step_db`.
void RssiCalibrator::RefitFromFloor(BandState& band) {
  const double sd = model_->params().shadow_sd_db;
  const double w = model_->params().outlier_weight;
  std::vector<double> total = band.floor_nll;
  for (const auto& [ap_index, count] : band.floor_levels_of_ap) {
    if (count == 0) continue;
    const ApFloor& floor = FloorOf(ap_index);
    for (size_t k = 0; k < kFloorGridSize; ++k) {
      const double p = band.floor_low_dbm + static_cast<double>(k) * kFloorGridStepDb;
      double heard = 0.0;
      for (size_t b = 0; b < floor.weight.size(); ++b) {
        heard +=
            floor.weight[b] * ((1.0 - w) * Above(band.weakest_dbm, p - floor.loss_db[b], sd) + w);
      }
      total[k] += static_cast<double>(count) * std::log(std::max(heard, 1e-300));
    }
  }
  const size_t best =
      static_cast<size_t>(std::min_element(total.begin(), total.end()) - total.begin());
  const double best_dbm = band.floor_low_dbm + static_cast<double>(best) * kFloorGridStepDb;
  *band.p0_dbm += std::clamp(best_dbm - *band.p0_dbm, -options_.max_step_db, options_.max_step_db);
  band.n += band.since_floor_refit;
  band.since_floor_refit = 0;
}

void RssiCalibrator::Initialise(BandFamily family, BandState& band) {
  size_t with_fix = 0;
  double weakest_dbm = 0.0;
  for (const Sample& sample : band.samples) {
    with_fix += sample.distance_m >= 0.0;
    weakest_dbm = std::min(weakest_dbm, sample.level_dbm);
  }
  const RssiModel& model = *model_;
  const double sd = model.params().shadow_sd_db;
  const double w = model.params().outlier_weight;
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
    // Per AP heard: its free floor's distance bins as path losses 10 n log10 d (mu(d) = P0 minus
    // that), with their weights, so the scan below computes no logarithm per bin and P0.
    std::map<int, size_t> floor_of_ap;
    std::vector<const ApFloor*> floors;
    std::vector<size_t> floor_of_sample;
    for (const Sample& sample : band.samples) {
      auto [it, inserted] = floor_of_ap.try_emplace(sample.ap_index, floors.size());
      if (inserted) floors.push_back(&FloorOf(sample.ap_index));
      floor_of_sample.push_back(it->second);
    }
    std::vector<double> heard(floors.size());  // per AP: P(level >= weakest)
    p0 = MinimizeScan(
        [&](double p) {
          for (size_t a = 0; a < floors.size(); ++a) {
            heard[a] = 0.0;
            for (size_t b = 0; b < floors[a]->weight.size(); ++b) {
              heard[a] += floors[a]->weight[b] *
                          ((1.0 - w) * Above(weakest_dbm, p - floors[a]->loss_db[b], sd) + w);
            }
          }
          double total = 0.0;
          for (size_t i = 0; i < band.samples.size(); ++i) {
            const ApFloor& floor = *floors[floor_of_sample[i]];
            double density = 0.0;
            for (size_t b = 0; b < floor.weight.size(); ++b) {
              density += floor.weight[b] *
                         model.DensityAroundMean(band.samples[i].level_dbm, p - floor.loss_db[b]);
            }
            total -= std::log(std::max(density, 1e-300)) -
                     std::log(std::max(heard[floor_of_sample[i]], 1e-300));
          }
          return total;
        },
        kP0SearchLowDbm, kP0SearchHighDbm, 0.5);
  }
  band.p0_dbm = p0;
  band.n = band.samples.size();
  if (2 * with_fix < band.samples.size()) {
    StartFloorLearning(band);
    band.weakest_dbm = weakest_dbm;
    for (const Sample& sample : band.samples) AddToFloor(band, sample, 1.0);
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
  for (const RssiLevel& level : levels) {
    double distance_m = -1.0;
    if (confident) {
      const Eigen::Vector3d device(prior->position_m.x(), prior->position_m.y(), prior->z_m);
      distance_m = (ap_positions_m_[level.ap_index] - device).norm();
    }
    const Sample sample{level.ap_index, level.level_dbm, distance_m};
    BandState& band = bands_[level.family];
    if (!band.p0_dbm) {
      band.samples.push_back(sample);
      if (band.samples.size() >= options_.init_samples) Initialise(level.family, band);
      continue;
    }
    if (!confident) {
      if (band.floor_nll.empty()) continue;  // initialised from fixes: they teach it
      AddToFloor(band, sample, 1.0);
      while (band.floor_window.size() > kFloorWindowLevels) {
        const Sample dropped = band.floor_window.front();
        band.floor_window.pop_front();
        AddToFloor(band, dropped, -1.0);
      }
      if (++band.since_floor_refit >= options_.init_samples) RefitFromFloor(band);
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
