#include "core/self_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iterator>
#include <limits>
#include <numeric>
#include <span>
#include <tuple>
#include <utility>

#include "core/band.h"
#include "core/calibration.h"
#include "core/nelder_mead.h"
#include "core/ranging.h"

namespace rttloc::core {
namespace {

// The floor mixture is tabulated on corrected ranges [kMixtureLowM, kMixtureHighM].
constexpr double kMixtureLowM = -20.0;
constexpr double kMixtureHighM = 260.0;
constexpr double kMixtureStepM = 0.25;
constexpr double kDistanceBinM = 0.5;

// Where an initial offset is searched for, per mode.
constexpr double kOneSidedSearchLowM = 0.0, kOneSidedSearchHighM = 3000.0;
constexpr double kTwoSidedSearchLowM = -10.0, kTwoSidedSearchHighM = 10.0;
// An initialisation from fixes searches this far either side of the ranges' median excess.
constexpr double kFixInitWindowM = 150.0;
// A check from fixes needs this many clusters (one AP near one place) to be surer than one from
// the floor: a device standing still hears a small vendor's APs as one or two clusters, whose
// position-dependent error alone put fresh estimates 20-47 m from the true offset (BENCHMARKS,
// "Stale state files").
constexpr size_t kMinFixClusters = 3;

// The refit's likelihood table: its step, and how far it reaches beyond a refit's search so the
// offset can move a while before the table has to move with it.
constexpr double kNllStepM = 0.25;
constexpr double kNllMarginM = 5.0;

// The 10 m cell of the floor a fix is in: the place its samples share an excess with.
std::pair<int, int> PlaceCell(const Eigen::Vector2d& fix_m) {
  return {static_cast<int>(std::floor(fix_m.x() / kClusterCellM)),
          static_cast<int>(std::floor(fix_m.y() / kClusterCellM))};
}

// The joint floor start: its lattice of places; how far each round searches (the first twice a
// floor start's doubt, or the floor's farthest distance if that is more), in how many steps a
// round's first scan goes, and the finest step; how many recent ranges a key needs to take part;
// how often it is repeated; which places a key's scan skips (where the other keys' densities are
// below this part of the epoch's best); and every how many epochs the common move reads.
constexpr double kJointLatticeM = 4.0;
constexpr double kJointReachM[] = {60.0, 10.0, 4.0};
constexpr double kJointScanSteps = 60.0;
constexpr double kJointFinestStepM = 0.5;
constexpr size_t kJointMinRanges = 20;
constexpr uint64_t kJointEveryEpochs = 20;
constexpr double kJointPlaceCutoff = 1e-4;
constexpr size_t kJointCommonStride = 4;
// A floor so large that 4 m would give more places than this gets a coarser lattice: an estimate's
// cost grows with the places (the hotel has 891).
constexpr double kJointMostPlaces = 2000.0;
// The still start's reach round a place's median offset, and the spacing of its finer grid.
constexpr double kStillReachM = 8.0;
constexpr double kStillFineM = 1.0;
constexpr size_t kStillFittedPlaces = 8;
// How fast a walker goes, for the walk that judges the still start; and how near (in lattice
// spacings) the lattice's neighbours of a place are.
constexpr double kWalkerSpeedMps = 1.4;
constexpr double kNeighbourSpacings = 1.5;

// The least of f within `reach_m` of `centre_m`: a scan in kJointScanSteps steps (of 2 m at the
// least), then scans a quarter as coarse around the best point, and a golden-section search at the
// finest step. Only the last needs MinimizeScan's search; before it a scan is enough.
double CoarseToFineScan(const std::function<double(double)>& f, double centre_m, double reach_m) {
  double step_m = std::max(4.0 * kJointFinestStepM, 2.0 * reach_m / kJointScanSteps);
  double low_m = centre_m - reach_m, high_m = centre_m + reach_m;
  for (;;) {
    const double finer_m = std::max(kJointFinestStepM, 0.25 * step_m);
    if (step_m <= kJointFinestStepM) return MinimizeScan(f, low_m, high_m, step_m);
    double best_m = low_m, best = f(low_m);
    for (double x_m = low_m + step_m; x_m <= high_m; x_m += step_m) {
      if (const double value = f(x_m); value < best) best_m = x_m, best = value;
    }
    low_m = best_m - step_m, high_m = best_m + step_m;
    step_m = finer_m;
  }
}

}  // namespace

Result<void> SelfCalibrationOptions::Validate() const {
  if (!(floor_init_sd_m >= 0.0 && fix_init_sd_m >= 0.0 && min_sd_m >= 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "offset sds must not be negative");
  }
  if (floor_init_min_aps < 1 || floor_init_patience < 1) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "floor initialisation needs >= 1 AP and patience");
  }
  if (init_samples < 5 || refit_every < 5 || window < refit_every) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "self-calibration wants >= 5 initial samples, >= 5 per refit, and a window "
                     "of at least one refit");
  }
  if (!(max_step_m > 0.0) || !(max_fix_accuracy_m > 0.0) || !(max_fix_age_s > 0.0) ||
      !(mismatch_m > 0.0)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "self-calibration step, fix accuracy, fix age and mismatch must be positive");
  }
  return Ok();
}

std::string_view OffsetSourceName(OffsetSource source) {
  switch (source) {
    case OffsetSource::kSite:
      return "site";
    case OffsetSource::kPrior:
      return "prior";
    case OffsetSource::kInitialised:
      return "initialised";
    case OffsetSource::kLearned:
      return "learned";
    case OffsetSource::kRestored:
      return "restored";
  }
  return "?";
}

Result<OffsetSource> ParseOffsetSource(std::string_view name) {
  for (OffsetSource source : {OffsetSource::kSite, OffsetSource::kPrior, OffsetSource::kInitialised,
                              OffsetSource::kLearned, OffsetSource::kRestored}) {
    if (OffsetSourceName(source) == name) return source;
  }
  return MakeError(ErrorCode::kParse, "unknown offset source '" + std::string(name) + "'");
}

SelfCalibrator::SelfCalibrator(const Site& site, const GridMap& map,
                               const SelfCalibrationOptions& options,
                               const OneSidedModel& one_sided, const ObservationModel& two_sided)
    : map_(&map), options_(options), one_sided_(&one_sided), two_sided_(&two_sided) {
  for (const SiteAp& ap : site.aps) {
    ap_positions_m_.emplace_back(ap.position.x(), ap.position.y(),
                                 site.AbsoluteZ(ap.level, ap.position.z()));
  }
  if (options_.enabled && options_.joint_epochs > 0) {
    const double free_m2 = static_cast<double>(map.free_count()) * map.cell_m() * map.cell_m();
    lattice_spacing_m_ = std::max(kJointLatticeM, std::sqrt(free_m2 / kJointMostPlaces));
    lattice_m_ = FreeFloorLattice(map, lattice_spacing_m_);
    double farthest_m = 0.0;
    for (const Eigen::Vector3d& ap : ap_positions_m_) {
      for (const Eigen::Vector3d& place : lattice_m_) {
        farthest_m = std::max(farthest_m, (place - ap).norm());
      }
    }
    farthest_m_ = farthest_m;
    distance_bins_ = static_cast<size_t>(std::lround(farthest_m / kDistanceBinM)) + 1;
    for (const Eigen::Vector3d& ap : ap_positions_m_) {
      std::vector<uint32_t>& bins = lattice_bins_.emplace_back();
      for (const Eigen::Vector3d& place : lattice_m_) {
        bins.push_back(static_cast<uint32_t>(std::lround((place - ap).norm() / kDistanceBinM)));
      }
    }
  }
  for (const OffsetEntry& entry : site.offsets) {
    KeyState state;
    state.learned = {entry.key, entry.offset_m, 0, OffsetSource::kSite, false, 0.0};
    state.usable = true;
    state.checking = options_.enabled && entry.key.mode == RangingMode::kOneSided;
    state.from_site = true;
    keys_[entry.key] = std::move(state);
  }
}

const ObservationModel& SelfCalibrator::ModelFor(RangingMode mode) const {
  return mode == RangingMode::kOneSided ? *one_sided_ : *two_sided_;
}

double SelfCalibrator::Prior(const OffsetKey& key) const {
  return key.mode == RangingMode::kOneSided ? options_.one_sided_prior_m : 0.0;
}

LearnedOffset SelfCalibrator::PriorOffset(const OffsetKey& key) const {
  // Two-sided offsets are a metre or two: 0 m with a metre of doubt is usable from the start.
  const bool two_sided = key.mode == RangingMode::kTwoSided;
  return {key, Prior(key), 0, OffsetSource::kPrior, false, two_sided ? 1.0 : 0.0};
}

std::optional<SelfCalibrator::OffsetInUse> SelfCalibrator::Offset(const OffsetKey& key) const {
  auto it = keys_.find(key);
  if (it != keys_.end()) {
    if (!it->second.usable) return std::nullopt;
    return OffsetInUse{it->second.learned.offset_m, it->second.learned.sd_m,
                       PlaceDoubt(it->second)};
  }
  if (key.mode == RangingMode::kTwoSided) {
    const LearnedOffset prior = PriorOffset(key);
    return OffsetInUse{prior.offset_m, prior.sd_m};
  }
  return std::nullopt;
}

const std::vector<float>& SelfCalibrator::FloorMixture(int ap_index, RangingMode mode) {
  auto [it, inserted] = mixtures_.try_emplace({ap_index, mode});
  if (!inserted) return it->second;
  const std::vector<double> weights =
      FreeCellDistanceHistogram(*map_, ap_positions_m_[ap_index], kDistanceBinM);
  const ObservationModel& model = ModelFor(mode);
  const size_t count = static_cast<size_t>((kMixtureHighM - kMixtureLowM) / kMixtureStepM) + 1;
  std::vector<float>& mixture = it->second;
  mixture.assign(count, 0.0f);
  double total = 0.0;
  for (double w : weights) total += w;
  for (size_t k = 0; k < count; ++k) {
    const double r = kMixtureLowM + static_cast<double>(k) * kMixtureStepM;
    double density = 0.0;
    for (size_t bin = 0; bin < weights.size(); ++bin) {
      if (weights[bin] == 0.0) continue;
      density += weights[bin] * model.Density(r, (static_cast<double>(bin) + 0.5) * kDistanceBinM);
    }
    mixture[k] = static_cast<float>(density / total);
  }
  return mixture;
}

// Per AP, runs of distances each within kClusterCellM of its run's nearest. A device that stays put
// is one cluster per AP however its fixes jitter; one that walks round an AP at one distance is one
// too, which errs on the side of doubt.
size_t SelfCalibrator::FixClusters(const std::deque<Sample>& samples) {
  std::vector<std::pair<int32_t, float>> ap_distances;
  for (const Sample& sample : samples) {
    if (sample.distance_m >= 0.0f) ap_distances.emplace_back(sample.ap_index, sample.distance_m);
  }
  std::sort(ap_distances.begin(), ap_distances.end());
  size_t clusters = 0;
  for (size_t i = 0, run = 0; i < ap_distances.size(); ++i) {
    if (i == 0 || ap_distances[i].first != ap_distances[run].first ||
        ap_distances[i].second - ap_distances[run].second >= kClusterCellM) {
      ++clusters;
      run = i;
    }
  }
  return clusters;
}

std::optional<SelfCalibrator::InitialEstimate> SelfCalibrator::EstimateInitial(
    RangingMode mode, const std::deque<Sample>& samples) {
  const bool one_sided = mode == RangingMode::kOneSided;
  const double low = one_sided ? kOneSidedSearchLowM : kTwoSidedSearchLowM;
  const double high = one_sided ? kOneSidedSearchHighM : kTwoSidedSearchHighM;
  size_t with_fix = 0;
  std::vector<int> aps;
  for (const Sample& sample : samples) {
    with_fix += sample.distance_m >= 0.0;
    if (std::find(aps.begin(), aps.end(), sample.ap_index) == aps.end())
      aps.push_back(sample.ap_index);
  }
  const bool from_fixes = 2 * with_fix >= samples.size();
  if (!from_fixes && aps.size() < options_.floor_init_min_aps &&
      samples.size() < options_.floor_init_patience * options_.init_samples) {
    return std::nullopt;  // wait for fixes from the other keys
  }
  if (from_fixes) {
    // The filter already knows roughly where it is: fit the offset to those fixes.
    const ObservationModel& model = ModelFor(mode);
    auto nll = [&](double o) {
      double total = 0.0;
      for (const Sample& sample : samples) {
        if (sample.distance_m >= 0.0) {
          total -= std::log(model.Density(sample.measured_m - o, sample.distance_m));
        }
      }
      return total;
    };
    // Most ranges put the offset near range - distance: the scan need only cover the median of
    // that +-kFixInitWindowM (on the same 0.5 m lattice as the whole search), not 3000 m, which
    // took an epoch 7-11 ms.
    std::vector<double> implied;
    for (const Sample& sample : samples) {
      if (sample.distance_m >= 0.0) implied.push_back(sample.measured_m - sample.distance_m);
    }
    const auto middle = implied.begin() + static_cast<std::ptrdiff_t>(implied.size() / 2);
    std::nth_element(implied.begin(), middle, implied.end());
    constexpr double kScanStepM = 0.5;
    const double scan_low = std::max(
        low, low + kScanStepM * std::floor((*middle - kFixInitWindowM - low) / kScanStepM));
    const double scan_high = std::min(high, *middle + kFixInitWindowM);
    return InitialEstimate{MinimizeScan(nll, scan_low, std::max(scan_low, scan_high), kScanStepM),
                           options_.fix_init_sd_m, true};
  }
  return InitialEstimate{FloorMixtureEstimate(mode, samples), options_.floor_init_sd_m, false};
}

double SelfCalibrator::FloorMixtureEstimate(RangingMode mode, const std::deque<Sample>& samples) {
  std::vector<const std::vector<float>*> mixtures;
  for (const Sample& sample : samples) mixtures.push_back(&FloorMixture(sample.ap_index, mode));
  // Off the mixture's table, a corrected range is as unlikely as an outlier can be.
  const float floor = static_cast<float>(ModelFor(mode).Density(1e6, 10.0));
  auto nll = [&](double o) {
    double total = 0.0;
    for (size_t i = 0; i < samples.size(); ++i) {
      const double u = (samples[i].measured_m - o - kMixtureLowM) / kMixtureStepM;
      const std::vector<float>& mixture = *mixtures[i];
      float density = floor;
      if (u >= 0.0 && u < static_cast<double>(mixture.size() - 1)) {
        density = std::max(floor, mixture[static_cast<size_t>(u + 0.5)]);
      }
      total -= std::log(density);
    }
    return total;
  };
  const bool one_sided = mode == RangingMode::kOneSided;
  return MinimizeScan(nll, one_sided ? kOneSidedSearchLowM : kTwoSidedSearchLowM,
                      one_sided ? kOneSidedSearchHighM : kTwoSidedSearchHighM, 0.5);
}

void SelfCalibrator::Initialise(KeyState& state) {
  std::optional<InitialEstimate> estimate = EstimateInitial(state.learned.key.mode, state.samples);
  if (!estimate) return;
  if (!estimate->from_fixes && state.learned.key.mode == RangingMode::kOneSided &&
      !lattice_m_.empty()) {
    // A key first heard after the joint starts starts from whole epochs too, but with every other
    // key held, since moving them all again drifts (BENCHMARKS, the hotel's walk 2).
    const bool open = JointStartsOpen();
    if (open && first_floor_start_epoch_ == 0) first_floor_start_epoch_ = epochs_;
    const std::map<OffsetKey, double> joint =
        JointOffsets(&state.learned.key, estimate->offset_m, /*hold_others=*/!open);
    if (auto it = joint.find(state.learned.key); it != joint.end()) {
      estimate->offset_m = it->second;
      state.joint = open;
    }
    if (open) TakeJointOffsets(joint, &state.learned.key);
  }
  Adopt(state, *estimate, state.samples.size());
  NoteChange(state, true, estimate->from_fixes);
  state.usable = true;
  // Learning starts afresh: the samples kept are those with a distance.
  std::erase_if(state.samples, [](const Sample& sample) { return sample.distance_m < 0.0; });
  for (const Sample& sample : state.samples) CountInCell(state, sample, 1);
}

bool SelfCalibrator::JointStartsOpen() const {
  return !lattice_m_.empty() && (first_floor_start_epoch_ == 0 ||
                                 epochs_ <= first_floor_start_epoch_ + options_.joint_epochs);
}

void SelfCalibrator::RecordEpoch(const std::vector<ObservedRange>& ranges) {
  ++epochs_;
  if (lattice_m_.empty()) return;
  // The density table is the most of the joint starts' memory: each late start builds it again.
  if (!JointStartsOpen()) {
    std::vector<float>().swap(fit_table_);
    std::vector<float>().swap(fit_nll_);
  }
  RecentEpoch& epoch = recent_epochs_.emplace_back(RecentEpoch{now_s_, {}});
  for (const ObservedRange& range : ranges) {
    if (range.key.mode == RangingMode::kOneSided) {
      epoch.ranges.push_back({range.key, static_cast<int32_t>(range.ap_index), range.measured_m});
    }
  }
  while (recent_epochs_.size() > options_.joint_epochs) recent_epochs_.pop_front();
}

void SelfCalibrator::RepeatJointStart() {
  if (first_floor_start_epoch_ == 0 || epochs_ == first_floor_start_epoch_ || !JointStartsOpen() ||
      (epochs_ - first_floor_start_epoch_) % kJointEveryEpochs != 0) {
    return;
  }
  TakeJointOffsets(JointOffsets(nullptr, 0.0), nullptr);
}

void SelfCalibrator::TakeJointOffsets(const std::map<OffsetKey, double>& joint,
                                      const OffsetKey* starting) {
  for (const auto& [key, offset_m] : joint) {
    auto it = keys_.find(key);
    if (it == keys_.end() || !it->second.joint || !it->second.usable ||
        (starting && key == *starting) || it->second.learned.offset_m == offset_m) {
      continue;
    }
    it->second.learned.offset_m = offset_m;
    NoteChange(it->second, false, false);
  }
}

void SelfCalibrator::BuildFitTable() {
  OneSidedModelParams constant_spread = one_sided_->params();
  constant_spread.sigma_slope = 0.0;
  constant_spread.beta_per_m = 0.0;
  const OneSidedModel model(constant_spread);
  const size_t steps = static_cast<size_t>((kMixtureHighM - kMixtureLowM) / kMixtureStepM) + 1;
  fit_table_.resize(steps * distance_bins_);
  for (size_t k = 0; k < steps; ++k) {
    model.Tabulate(kMixtureLowM + static_cast<double>(k) * kMixtureStepM, kDistanceBinM,
                   std::span<float>(&fit_table_[k * distance_bins_], distance_bins_));
  }
  fit_floor_ = static_cast<float>(model.Density(1e6, 10.0));
  fit_nll_.resize(fit_table_.size());
  for (size_t i = 0; i < fit_table_.size(); ++i) {
    fit_nll_[i] = -std::log(std::max(fit_floor_, fit_table_[i]));
  }
}

void SelfCalibrator::MultiplyFit(int ap_index, double corrected_m, std::span<const uint32_t> places,
                                 std::span<double> product) const {
  const std::vector<uint32_t>& bins = lattice_bins_[static_cast<size_t>(ap_index)];
  const double u = (corrected_m - kMixtureLowM) / kMixtureStepM;
  const size_t steps = fit_table_.size() / distance_bins_;
  if (!(u >= 0.0 && u < static_cast<double>(steps - 1))) {
    for (size_t q = 0; q < places.size(); ++q) product[q] *= fit_floor_;
    return;
  }
  const auto k = static_cast<size_t>(u);
  const auto fraction = static_cast<float>(u - static_cast<double>(k));
  const float* low = &fit_table_[k * distance_bins_];
  const float* high = low + distance_bins_;
  for (size_t q = 0; q < places.size(); ++q) {
    const uint32_t bin = bins[places[q]];
    product[q] *= std::max(fit_floor_, low[bin] + fraction * (high[bin] - low[bin]));
  }
}

std::map<OffsetKey, double> SelfCalibrator::JointOffsets(const OffsetKey* starting,
                                                         double starting_m, bool hold_others) {
  if (fit_table_.empty()) BuildFitTable();
  if (lattice_neighbours_.empty()) FindLatticeNeighbours();
  // The keys with enough recent ranges: moved (starting, still collecting, or started jointly)
  // or held at their offsets.
  std::map<OffsetKey, std::deque<Sample>> heard;
  for (const RecentEpoch& epoch : recent_epochs_) {
    for (const EpochRange& range : epoch.ranges) {
      heard[range.key].push_back({range.measured_m, -1.0f, range.ap_index});
    }
  }
  std::vector<OffsetKey> keys;
  std::vector<double> offsets;
  std::vector<bool> moved;
  std::map<OffsetKey, size_t> index;
  for (const auto& [key, ranges] : heard) {
    const bool is_starting = starting && key == *starting;
    if (ranges.size() < kJointMinRanges && !is_starting) continue;
    auto it = keys_.find(key);
    const bool usable = !is_starting && it != keys_.end() && it->second.usable;
    if (hold_others && !is_starting && !usable) continue;  // nothing to hold it at
    index[key] = keys.size();
    keys.push_back(key);
    moved.push_back(is_starting || (!hold_others && (!usable || it->second.joint)));
    offsets.push_back(is_starting ? starting_m
                      : usable    ? it->second.learned.offset_m
                                  : FloorMixtureEstimate(RangingMode::kOneSided, ranges));
  }
  std::vector<std::vector<JointRange>> epochs;
  std::vector<double> times_s;
  for (const RecentEpoch& epoch : recent_epochs_) {
    std::vector<JointRange> kept;
    for (const EpochRange& range : epoch.ranges) {
      if (auto it = index.find(range.key); it != index.end()) {
        kept.push_back({it->second, range.ap_index, range.measured_m});
      }
    }
    if (kept.empty()) continue;
    epochs.push_back(std::move(kept));
    times_s.push_back(epoch.t_s);
  }
  const size_t places = lattice_m_.size();
  std::vector<uint32_t> every_place(places);
  for (size_t p = 0; p < places; ++p) every_place[p] = static_cast<uint32_t>(p);
  std::vector<double> product(places);
  // -log of the mean over the places of an epoch's product, its sum known.
  auto mean_nll = [&](double sum) {
    return -std::log(std::max(sum / static_cast<double>(places), 1e-300));
  };
  for (size_t round = 0; round < std::size(kJointReachM); ++round) {
    const double reach_m =
        round == 0 ? std::max(kJointReachM[0], farthest_m_) : kJointReachM[round];
    auto common = [&](double shift_m) {
      double total = 0.0;
      for (size_t e = 0; e < epochs.size(); e += kJointCommonStride) {
        bool moves = false;
        std::fill(product.begin(), product.end(), 1.0);
        for (const JointRange& range : epochs[e]) {
          moves = moves || moved[range.key];
          const double shift = moved[range.key] ? shift_m : 0.0;
          MultiplyFit(range.ap_index, range.measured_m - offsets[range.key] - shift, every_place,
                      product);
        }
        if (moves) total += mean_nll(std::accumulate(product.begin(), product.end(), 0.0));
      }
      return total;
    };
    // One key moving alone needs no common move: its own scan is the same search, on every epoch.
    if (std::count(moved.begin(), moved.end(), true) > 1) {
      const double shift_m = CoarseToFineScan(common, 0.0, reach_m);
      for (size_t j = 0; j < keys.size(); ++j) {
        if (moved[j]) offsets[j] += shift_m;
      }
    }
    for (size_t j = 0; j < keys.size(); ++j) {
      if (!moved[j]) continue;
      // The other keys' part of each of key j's epochs, over the places they leave plausible.
      struct Epoch {
        const std::vector<JointRange>* ranges;
        std::vector<uint32_t> places;
        std::vector<double> others;
      };
      std::vector<Epoch> own;
      for (const std::vector<JointRange>& epoch : epochs) {
        if (std::none_of(epoch.begin(), epoch.end(),
                         [&](const JointRange& range) { return range.key == j; })) {
          continue;
        }
        std::fill(product.begin(), product.end(), 1.0);
        for (const JointRange& range : epoch) {
          if (range.key != j) {
            MultiplyFit(range.ap_index, range.measured_m - offsets[range.key], every_place,
                        product);
          }
        }
        const double best = *std::max_element(product.begin(), product.end());
        Epoch& kept = own.emplace_back();
        kept.ranges = &epoch;
        for (size_t p = 0; p < places; ++p) {
          if (product[p] >= kJointPlaceCutoff * best) {
            kept.places.push_back(static_cast<uint32_t>(p));
            kept.others.push_back(product[p]);
          }
        }
      }
      std::vector<double> live;
      auto alone = [&](double offset_m) {
        double total = 0.0;
        for (const Epoch& epoch : own) {
          live.assign(epoch.others.begin(), epoch.others.end());
          for (const JointRange& range : *epoch.ranges) {
            if (range.key == j) {
              MultiplyFit(range.ap_index, range.measured_m - offset_m, epoch.places, live);
            }
          }
          total += mean_nll(std::accumulate(live.begin(), live.end(), 0.0));
        }
        return total;
      };
      offsets[j] = CoarseToFineScan(alone, offsets[j], reach_m);
    }
  }
  // A device that stands still gives every epoch from one place, which the fit above, a place of
  // its own for each epoch, misreads: there an offset can put the place at the floor's edge, and
  // the fixes then agree with it (BENCHMARKS, "The still start"). So the offsets fitted at one
  // place are the other candidate, and the one under which the epochs are likelier with the
  // device walking is taken.
  if (std::vector<double> still = StillOffsets(epochs, offsets, moved);
      still != offsets && WalkNll(epochs, times_s, still) < WalkNll(epochs, times_s, offsets)) {
    offsets = std::move(still);
  }
  std::map<OffsetKey, double> joint;
  for (size_t j = 0; j < keys.size(); ++j) {
    if (moved[j]) joint[keys[j]] = offsets[j];
  }
  return joint;
}

double SelfCalibrator::FitNll(double corrected_m, uint32_t bin) const {
  const double u = (corrected_m - kMixtureLowM) / kMixtureStepM;
  const size_t steps = fit_nll_.size() / distance_bins_;
  if (!(u >= 0.0 && u < static_cast<double>(steps - 1)) || bin >= distance_bins_) {
    return -std::log(fit_floor_);
  }
  const auto k = static_cast<size_t>(u);
  const double fraction = u - static_cast<double>(k);
  const float low = fit_nll_[k * distance_bins_ + bin];
  const float high = fit_nll_[(k + 1) * distance_bins_ + bin];
  return low + fraction * (high - low);
}

std::vector<double> SelfCalibrator::StillOffsets(const std::vector<std::vector<JointRange>>& epochs,
                                                 const std::vector<double>& offsets,
                                                 const std::vector<bool>& moved) const {
  // At one place the epochs are one bag of ranges: each (key, AP)'s, counted per kMixtureStepM.
  struct Count {
    int32_t ap_index;
    double measured_m;
    double count;
  };
  std::vector<std::vector<Count>> counts(offsets.size());
  {
    std::map<std::tuple<size_t, int32_t, long>, double> bag;
    for (const std::vector<JointRange>& epoch : epochs) {
      for (const JointRange& range : epoch) {
        bag[{range.key, range.ap_index, std::lround(range.measured_m / kMixtureStepM)}] += 1.0;
      }
    }
    for (const auto& [where, count] : bag) {
      const auto& [key, ap_index, step] = where;
      counts[key].push_back({ap_index, static_cast<double>(step) * kMixtureStepM, count});
    }
  }
  OneSidedModelParams constant_spread = one_sided_->params();
  constant_spread.sigma_slope = 0.0;
  constant_spread.beta_per_m = 0.0;
  // The negative log-likelihood at a place (`bin_of` gives its distance bin from an AP), each
  // moved key at the median of its ranges minus their mean (`fit`: at its best offset, searched
  // from there, kept in `fitted`).
  std::vector<double> mean_by_bin_m(distance_bins_);
  for (size_t bin = 0; bin < distance_bins_; ++bin) {
    mean_by_bin_m[bin] = OneSidedMean(constant_spread, static_cast<double>(bin) * kDistanceBinM);
  }
  std::vector<double> fitted(offsets);
  std::vector<uint32_t> bins;
  std::vector<double> residuals_m;
  auto at_place = [&](const auto& bin_of, bool fit) {
    double total = 0.0;
    for (size_t j = 0; j < offsets.size(); ++j) {
      const std::vector<Count>& own = counts[j];
      bins.resize(own.size());
      residuals_m.resize(own.size());
      for (size_t i = 0; i < own.size(); ++i) {
        bins[i] = bin_of(own[i].ap_index);
        const double mean_m =
            bins[i] < distance_bins_
                ? mean_by_bin_m[bins[i]]
                : OneSidedMean(constant_spread, static_cast<double>(bins[i]) * kDistanceBinM);
        residuals_m[i] = own[i].measured_m - mean_m;
      }
      auto nll = [&](double offset_m) {
        double sum = 0.0;
        for (size_t i = 0; i < own.size(); ++i) {
          sum += own[i].count * FitNll(own[i].measured_m - offset_m, bins[i]);
        }
        return sum;
      };
      double offset_m = offsets[j];
      if (moved[j] && !own.empty()) {
        // The median over the bag's entries, not its ranges: only a start for the search.
        auto middle = residuals_m.begin() + static_cast<std::ptrdiff_t>(residuals_m.size() / 2);
        std::nth_element(residuals_m.begin(), middle, residuals_m.end());
        offset_m = fit ? CoarseToFineScan(nll, *middle, kStillReachM) : *middle;
        fitted[j] = offset_m;
      }
      total += nll(offset_m);
    }
    return total;
  };
  auto lattice_place = [&](size_t p) {
    return [this, p](int32_t ap_index) { return lattice_bins_[static_cast<size_t>(ap_index)][p]; };
  };
  auto free_place = [&](const Eigen::Vector3d& place_m) {
    return [this, place_m](int32_t ap_index) {
      const double distance_m = (place_m - ap_positions_m_[static_cast<size_t>(ap_index)]).norm();
      return static_cast<uint32_t>(std::lround(distance_m / kDistanceBinM));
    };
  };
  // The lattice's places ranked at their median offsets; the best few fitted, and a finer grid
  // round the best of them, since the lattice's spacing would put the offsets off by up to its
  // half-diagonal.
  std::vector<std::pair<double, size_t>> ranked;
  for (size_t p = 0; p < lattice_m_.size(); ++p) {
    ranked.emplace_back(at_place(lattice_place(p), false), p);
  }
  const size_t fitted_places = std::min(ranked.size(), kStillFittedPlaces);
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(fitted_places),
                    ranked.end());
  double best_nll = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_place_m = Eigen::Vector3d::Zero();
  auto try_place = [&](const Eigen::Vector3d& place_m) {
    if (const double total = at_place(free_place(place_m), true); total < best_nll) {
      best_nll = total;
      best_place_m = place_m;
    }
  };
  for (size_t r = 0; r < fitted_places; ++r) try_place(lattice_m_[ranked[r].second]);
  const Eigen::Vector3d lattice_best_m = best_place_m;
  const double half_m = 0.5 * lattice_spacing_m_;
  for (double dx_m = -half_m; dx_m <= half_m; dx_m += kStillFineM) {
    for (double dy_m = -half_m; dy_m <= half_m; dy_m += kStillFineM) {
      if (dx_m != 0.0 || dy_m != 0.0) try_place(lattice_best_m + Eigen::Vector3d(dx_m, dy_m, 0.0));
    }
  }
  at_place(free_place(best_place_m), true);
  return fitted;
}

void SelfCalibrator::FindLatticeNeighbours() {
  lattice_neighbours_.resize(lattice_m_.size());
  for (size_t p = 0; p < lattice_m_.size(); ++p) {
    for (size_t q = 0; q < lattice_m_.size(); ++q) {
      const Eigen::Vector3d apart_m = lattice_m_[q] - lattice_m_[p];
      if (q != p && std::fabs(apart_m.z()) < 1e-6 &&
          apart_m.head<2>().norm() <= kNeighbourSpacings * lattice_spacing_m_) {
        lattice_neighbours_[p].push_back(static_cast<uint32_t>(q));
      }
    }
  }
}

double SelfCalibrator::WalkNll(const std::vector<std::vector<JointRange>>& epochs,
                               const std::vector<double>& times_s,
                               const std::vector<double>& offsets) const {
  const size_t places = lattice_m_.size();
  std::vector<uint32_t> every_place(places);
  std::iota(every_place.begin(), every_place.end(), 0u);
  std::vector<double> belief(places, 1.0 / static_cast<double>(places)), predicted(places);
  double nll = 0.0;
  for (size_t e = 0; e < epochs.size(); ++e) {
    const double gap_s = e == 0 ? 0.0 : std::max(0.0, times_s[e] - times_s[e - 1]);
    const double move = std::min(1.0, kWalkerSpeedMps * gap_s / lattice_spacing_m_);
    for (size_t p = 0; p < places; ++p) predicted[p] = (1.0 - move) * belief[p];
    for (size_t q = 0; q < places; ++q) {
      const std::vector<uint32_t>& next = lattice_neighbours_[q];
      if (next.empty()) {
        predicted[q] += move * belief[q];
        continue;
      }
      const double share = move * belief[q] / static_cast<double>(next.size());
      for (uint32_t p : next) predicted[p] += share;
    }
    for (const JointRange& range : epochs[e]) {
      MultiplyFit(range.ap_index, range.measured_m - offsets[range.key], every_place, predicted);
    }
    const double total = std::accumulate(predicted.begin(), predicted.end(), 0.0);
    if (!(total > 1e-300)) return std::numeric_limits<double>::infinity();
    nll -= std::log(total);
    for (size_t p = 0; p < places; ++p) belief[p] = predicted[p] / total;
  }
  return nll;
}

void SelfCalibrator::NoteChange(const KeyState& state, bool first, bool from_fixes) {
  constexpr size_t kMostChangesKept = 65536;
  if (changes_.size() >= kMostChangesKept) {
    changes_.erase(changes_.begin(), changes_.begin() + kMostChangesKept / 2);
  }
  changes_.push_back({now_s_, state.learned, first, from_fixes, Prior(state.learned.key)});
}

std::vector<OffsetChange> SelfCalibrator::TakeChanges() { return std::exchange(changes_, {}); }

void SelfCalibrator::Adopt(KeyState& state, const InitialEstimate& estimate, size_t ranges) const {
  state.learned.offset_m = estimate.offset_m;
  state.learned.sd_m = estimate.sd_m;
  state.learned.n = ranges;
  state.learned.source = OffsetSource::kInitialised;
  state.learned.mismatch =
      std::fabs(estimate.offset_m - Prior(state.learned.key)) > options_.mismatch_m;
  ClearNll(state);
  state.since_refit = 0;
}

void SelfCalibrator::CheckFirstRanges(KeyState& state) {
  const std::optional<InitialEstimate> estimate =
      EstimateInitial(state.learned.key.mode, state.first_ranges);
  if (!estimate) return;
  const size_t checked = state.first_ranges.size();
  const bool few_places = estimate->from_fixes && FixClusters(state.first_ranges) < kMinFixClusters;
  state.first_ranges.clear();
  // An offset stands unless a fresh start would reject it: more than twice that start's own
  // uncertainty away, which a short start's ranges cannot otherwise resolve. Fixes at too few
  // places say no more than the floor (a device standing still: BENCHMARKS, "Stale state files"),
  // and a check from them is followed by another.
  const double sd_m = few_places ? options_.floor_init_sd_m : estimate->sd_m;
  if (std::fabs(estimate->offset_m - state.learned.offset_m) <= 2.0 * sd_m) {
    state.floor_checked = true;
    state.checking = !estimate->from_fixes || few_places;
    if (!state.checking) state.first_ranges.shrink_to_fit();
    return;
  }
  state.checking = false;
  state.first_ranges.shrink_to_fit();
  const bool kept = state.from_site && !options_.refine_site_offsets;
  stale_offsets_.push_back({state.learned.key, state.learned.offset_m, estimate->offset_m, checked,
                            state.from_site, kept});
  if (kept) return;
  Adopt(state, *estimate, checked);
  NoteChange(state, false, estimate->from_fixes);
  // The samples the restored offset stood for are of another offset: forget them. The window's
  // own samples stay, since a (range, distance) pair does not depend on the offset.
  state.restored_samples = 0;
  state.restored_places = 0;
  state.learned.places = state.places;
}

size_t SelfCalibrator::RestoredWeight(const KeyState& state) const {
  const size_t fresh = state.samples.size();
  return std::min(state.restored_samples, options_.window - std::min(options_.window, fresh));
}

double SelfCalibrator::CellCap(const KeyState& state) {
  size_t occupied = 0;
  for (const CellNll& cell : state.cells) occupied += cell.samples > 0 ? 1 : 0;
  return static_cast<double>(state.samples.size()) /
         static_cast<double>(std::max<size_t>(1, occupied));
}

double SelfCalibrator::CountPlaces(KeyState& state) const {
  // Each cell's fixes share one error, and Refit weighs a cell as its samples up to CellCap: with
  // weights w_i those errors average to one of sd / sqrt(n), n = (sum w_i)^2 / sum w_i^2. A device
  // that stood at one place, but for a few early fixes in the cells round it, is so one place.
  const double cap = CellCap(state);
  double sum = 0.0, sum_of_squares = 0.0;
  for (const CellNll& cell : state.cells) {
    const double weight = std::min(static_cast<double>(cell.samples), cap);
    sum += weight;
    sum_of_squares += weight * weight;
  }
  const double effective = sum_of_squares > 0.0 ? sum * sum / sum_of_squares : 0.0;
  state.places = std::min(kMostOffsetPlaces, static_cast<size_t>(std::lround(effective)));
  // A restored offset's places count while its samples do (the cells may be the same ones).
  state.learned.places =
      RestoredWeight(state) > 0 ? std::max(state.restored_places, state.places) : state.places;
  return cap;
}

double SelfCalibrator::PlaceDoubt(const KeyState& state) const {
  if (state.learned.key.mode != RangingMode::kOneSided || state.learned.places == 0) return 0.0;
  return options_.max_fix_accuracy_m / std::sqrt(static_cast<double>(state.learned.places));
}

double SelfCalibrator::RefitReachM() const { return std::max(10.0, 4.0 * options_.max_step_m); }

void SelfCalibrator::AddToNll(KeyState& state, const Sample& sample, double sign, size_t first,
                              size_t last) const {
  if (sample.cell < 0) return;
  std::vector<double>& nll = state.cells[static_cast<size_t>(sample.cell)].nll;
  const ObservationModel& model = ModelFor(state.learned.key.mode);
  for (size_t k = first; k < last; ++k) {
    const double offset = state.nll_low_m + static_cast<double>(k) * kNllStepM;
    nll[k] -= sign * std::log(model.Density(sample.measured_m - offset, sample.distance_m));
  }
}

int32_t SelfCalibrator::CellOf(KeyState& state, const Eigen::Vector2d& fix_m) {
  const auto [it, inserted] =
      state.cell_of.emplace(PlaceCell(fix_m), static_cast<int32_t>(state.cells.size()));
  if (inserted) state.cells.emplace_back();
  return it->second;
}

void SelfCalibrator::CountInCell(KeyState& state, const Sample& sample, int sign) {
  if (sample.cell < 0) return;
  CellNll& cell = state.cells[static_cast<size_t>(sample.cell)];
  if (sign > 0) {
    if (cell.samples++ == 0 && state.nll_size > 0) cell.nll.assign(state.nll_size, 0.0);
  } else if (--cell.samples == 0) {
    cell.nll = {};  // a place left behind holds no memory
  }
}

void SelfCalibrator::ClearNll(KeyState& state) {
  state.nll_size = 0;
  for (CellNll& cell : state.cells) cell.nll = {};
}

void SelfCalibrator::RecentreNll(KeyState& state, double centre_m) const {
  const double half_m = RefitReachM() + kNllMarginM;
  const auto size = static_cast<ptrdiff_t>(std::lround(2.0 * half_m / kNllStepM)) + 1;
  // The new table stays on the old one's lattice, so the entries both cover are kept and only
  // the new ones are summed over the window: a move costs the window times the entries it adds.
  const ptrdiff_t shift =
      state.nll_size == 0 ? size : std::lround((centre_m - half_m - state.nll_low_m) / kNllStepM);
  if (std::abs(shift) >= size) {
    state.nll_low_m = centre_m - half_m;
    state.nll_size = static_cast<size_t>(size);
    for (CellNll& cell : state.cells) {
      if (cell.samples > 0) cell.nll.assign(state.nll_size, 0.0);
    }
    for (const Sample& sample : state.samples) AddToNll(state, sample, 1.0);
    return;
  }
  for (CellNll& cell : state.cells) {
    if (cell.samples == 0) continue;
    std::vector<double> moved(static_cast<size_t>(size), 0.0);
    for (ptrdiff_t k = std::max<ptrdiff_t>(0, -shift); k < std::min(size, size - shift); ++k) {
      moved[static_cast<size_t>(k)] = cell.nll[static_cast<size_t>(k + shift)];
    }
    cell.nll = std::move(moved);
  }
  state.nll_low_m += static_cast<double>(shift) * kNllStepM;
  const size_t first = shift > 0 ? static_cast<size_t>(size - shift) : 0;
  const size_t last = shift > 0 ? static_cast<size_t>(size) : static_cast<size_t>(-shift);
  for (const Sample& sample : state.samples) AddToNll(state, sample, 1.0, first, last);
}

void SelfCalibrator::Refit(KeyState& state) {
  // A cell weighs as its samples up to the window's mean per cell: a place where the device
  // stood for minutes counts as one place, not as the walk that follows it.
  const double per_cell = CountPlaces(state);
  // The maximum-likelihood offset of the window's samples within reach of the current one: the
  // table's best entry, refined by the parabola through it and its neighbours.
  const double current = state.learned.offset_m;
  const double reach = RefitReachM();
  const bool covered =
      state.nll_size > 0 && current - reach >= state.nll_low_m &&
      current + reach <= state.nll_low_m + static_cast<double>(state.nll_size - 1) * kNllStepM;
  if (!covered) RecentreNll(state, current);
  const auto first =
      static_cast<size_t>(std::ceil((current - reach - state.nll_low_m) / kNllStepM));
  const auto last =
      std::min(state.nll_size - 1,
               static_cast<size_t>(std::floor((current + reach - state.nll_low_m) / kNllStepM)));
  std::vector<double> nll(last + 1, 0.0);
  for (const CellNll& cell : state.cells) {
    if (cell.samples == 0) continue;
    const double weight = std::min(1.0, per_cell / static_cast<double>(cell.samples));
    for (size_t k = first; k <= last; ++k) nll[k] += weight * cell.nll[k];
  }
  size_t best_k = first;
  for (size_t k = first; k <= last; ++k) {
    if (nll[k] < nll[best_k]) best_k = k;
  }
  double best = state.nll_low_m + static_cast<double>(best_k) * kNllStepM;
  if (best_k > first && best_k < last) {
    const double left = nll[best_k - 1], middle = nll[best_k], right = nll[best_k + 1];
    const double curvature = left - 2.0 * middle + right;
    if (curvature > 0.0) best += 0.5 * kNllStepM * (left - right) / curvature;
  }
  // The samples behind a restored offset would still be in a window that never stopped until
  // new ones push them out, and their maximum and the window's combine as a weighted mean. The
  // samples of one place share its excess, so a restored offset learned at fewer places than the
  // window's weighs as that share of its samples: learned standing still, one place however long,
  // it gives way to a walk as the walk reaches new places.
  const auto fresh = static_cast<double>(state.samples.size());
  const auto fresh_places = static_cast<double>(state.places);
  const double restored =
      static_cast<double>(RestoredWeight(state)) *
      std::min(1.0, static_cast<double>(state.restored_places) / std::max(1.0, fresh_places));
  if (restored > 0.0) {
    best = (restored * state.restored_offset_m + fresh * best) / (restored + fresh);
  }
  const double step = std::clamp(best - current, -options_.max_step_m, options_.max_step_m);
  state.learned.offset_m = current + step;
  // Steps shrink as the offset settles: so does the doubt about it.
  state.learned.sd_m =
      std::max(options_.min_sd_m, std::min(state.learned.sd_m, 3.0 * std::fabs(step) + 0.5));
  state.learned.n += state.since_refit;
  state.learned.source = OffsetSource::kLearned;
  state.since_refit = 0;
  NoteChange(state, false, false);
}

void SelfCalibrator::Observe(double t_s, const std::vector<ObservedRange>& ranges,
                             const std::optional<PriorFix>& prior) {
  if (!options_.enabled) return;
  now_s_ = t_s;
  RecordEpoch(ranges);
  const bool confident = prior && prior->accuracy_m <= options_.max_fix_accuracy_m &&
                         t_s - prior->t_s <= options_.max_fix_age_s;
  for (const ObservedRange& range : ranges) {
    auto [it, inserted] = keys_.try_emplace(range.key);
    KeyState& state = it->second;
    if (inserted) {
      state.learned = PriorOffset(range.key);
      state.usable = range.key.mode == RangingMode::kTwoSided;
    }
    const bool site_kept =
        state.learned.source == OffsetSource::kSite && !options_.refine_site_offsets;
    if (site_kept && !state.checking) continue;
    double distance_m = -1.0;  // unknown
    if (confident) {
      const Eigen::Vector3d device(prior->position_m.x(), prior->position_m.y(), prior->z_m);
      distance_m = (ap_positions_m_[range.ap_index] - device).norm();
    }
    if (state.learned.source == OffsetSource::kPrior && range.key.mode == RangingMode::kOneSided) {
      state.samples.push_back({range.measured_m, static_cast<float>(distance_m),
                               static_cast<int32_t>(range.ap_index),
                               confident ? CellOf(state, prior->position_m) : -1});
      if (state.samples.size() >= options_.init_samples) Initialise(state);
      // Waiting for fixes: keep the freshest collection, half of it with distances at most.
      while (state.samples.size() > options_.floor_init_patience * options_.init_samples) {
        state.samples.pop_front();
      }
      continue;
    }
    if (state.checking && (confident || !state.floor_checked)) {
      state.first_ranges.push_back(
          {range.measured_m, static_cast<float>(distance_m), static_cast<int32_t>(range.ap_index)});
      if (state.first_ranges.size() >= options_.init_samples) CheckFirstRanges(state);
      while (state.first_ranges.size() > options_.floor_init_patience * options_.init_samples) {
        state.first_ranges.pop_front();
      }
    }
    if (site_kept || !confident) continue;
    const Sample sample{range.measured_m, static_cast<float>(distance_m),
                        static_cast<int32_t>(range.ap_index), CellOf(state, prior->position_m)};
    state.samples.push_back(sample);
    CountInCell(state, sample, 1);
    AddToNll(state, sample, 1.0);
    while (state.samples.size() > options_.window) {
      AddToNll(state, state.samples.front(), -1.0);
      CountInCell(state, state.samples.front(), -1);
      state.samples.pop_front();
    }
    if (state.places == 0) CountPlaces(state);  // the first place at once, the rest at refits
    if (++state.since_refit >= options_.refit_every) Refit(state);
  }
  RepeatJointStart();
}

std::string StaleOffsetMessage(const StaleOffset& stale) {
  char numbers[160];
  std::snprintf(numbers, sizeof numbers,
                " (%.1f m) is %.1f m from what its first %zu ranges say (%.1f m): ", stale.offset_m,
                std::fabs(stale.estimate_m - stale.offset_m), stale.ranges, stale.estimate_m);
  return std::string(stale.from_site ? "the site's offset of " : "the restored offset of ") +
         OffsetKeyText(stale.key) + numbers +
         (stale.kept ? "kept, since [Calibration] RefineSiteOffsets=no: is the site file's offset "
                       "out of date?"
                     : "learning it again from there");
}

std::string FirstOffsetMessage(const OffsetChange& change) {
  const LearnedOffset& offset = change.offset;
  char numbers[200];
  std::snprintf(numbers, sizeof numbers, " is %.1f m (doubt %.1f m), from %zu ranges ",
                offset.offset_m, offset.sd_m, offset.n);
  std::string message =
      "the first offset of " + OffsetKeyText(offset.key) + numbers +
      (change.from_fixes ? "against the filter's fixes" : "with the device anywhere on the floor");
  if (offset.mismatch) {
    std::snprintf(numbers, sizeof numbers, "; %.1f m from the prior (%.1f m)",
                  std::fabs(offset.offset_m - change.prior_m), change.prior_m);
    message += numbers;
    message += ": a gross mismatch (an AP of another make, or a firmware of its own?)";
  }
  return message;
}

std::vector<StaleOffset> SelfCalibrator::TakeStaleOffsets() {
  return std::exchange(stale_offsets_, {});
}

std::vector<LearnedOffset> SelfCalibrator::Offsets() const {
  std::vector<LearnedOffset> offsets;
  for (const auto& [key, state] : keys_) offsets.push_back(state.learned);
  return offsets;
}

void SelfCalibrator::Restore(const std::vector<LearnedOffset>& offsets) {
  for (const LearnedOffset& offset : offsets) {
    if (offset.source == OffsetSource::kPrior || offset.source == OffsetSource::kSite) continue;
    auto it = keys_.find(offset.key);
    if (it != keys_.end() && it->second.learned.source == OffsetSource::kSite) continue;
    KeyState& state = keys_[offset.key];
    state.learned = offset;
    state.learned.source = OffsetSource::kRestored;
    state.usable = true;
    state.restored_offset_m = offset.offset_m;
    state.restored_samples = offset.n;
    state.restored_places = offset.places;
    state.places = 0;
    // A one-sided offset may have changed since it was saved (another NIC, new AP firmware):
    // its first ranges are checked the way a first start would initialise it.
    state.checking = offset.key.mode == RangingMode::kOneSided;
    state.floor_checked = false;
    state.first_ranges.clear();
    state.samples.clear();
    ClearNll(state);
    state.cells.clear();
    state.cell_of.clear();
    state.since_refit = 0;
  }
}

}  // namespace rttloc::core
