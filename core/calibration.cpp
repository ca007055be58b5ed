#include "core/calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "core/evaluation.h"
#include "core/nelder_mead.h"
#include "core/split_mix64.h"

namespace rttloc::core {
namespace {

using SampleGroups = std::map<std::pair<int, OffsetKey>, std::vector<const CalibrationSample*>>;

SampleGroups GroupSamples(const std::vector<CalibrationSample>& samples,
                          std::optional<RangingMode> only_mode = std::nullopt) {
  SampleGroups groups;
  for (const CalibrationSample& sample : samples) {
    if (only_mode && sample.key.mode != *only_mode) continue;
    groups[{sample.group, sample.key}].push_back(&sample);
  }
  return groups;
}

double NegativeLogLikelihood(const std::vector<const CalibrationSample*>& samples,
                             const ObservationModel& model, double offset_m) {
  double total = 0.0;
  for (const CalibrationSample* sample : samples) {
    total -= std::log(model.Density(sample->measured_m - offset_m, sample->distance_m));
  }
  return total;
}

constexpr double kOffsetSearchSpanM = 30.0;  // around the guess

// Coarse scan then golden-section refinement: the likelihood may have side bumps from outliers.
double MostLikelyOffset(const std::vector<const CalibrationSample*>& samples,
                        const ObservationModel& model, double guess_m) {
  auto nll = [&](double offset) { return NegativeLogLikelihood(samples, model, offset); };
  return MinimizeScan(nll, guess_m - kOffsetSearchSpanM, guess_m + kOffsetSearchSpanM, 0.25);
}

OffsetFit FitOneOffset(const std::vector<const CalibrationSample*>& samples,
                       const ObservationModel& model, double guess_m) {
  auto nll = [&](double offset) { return NegativeLogLikelihood(samples, model, offset); };
  const double span_m = kOffsetSearchSpanM;
  OffsetFit fit;
  fit.offset_m = MostLikelyOffset(samples, model, guess_m);
  fit.n = samples.size();
  const double minimum = nll(fit.offset_m);
  // Profile interval: walk out in small steps until the log-likelihood has dropped by 1.92.
  const double step = 0.01;
  double lower = fit.offset_m, upper = fit.offset_m;
  while (lower > fit.offset_m - span_m && nll(lower - step) - minimum < 1.92) lower -= step;
  while (upper < fit.offset_m + span_m && nll(upper + step) - minimum < 1.92) upper += step;
  fit.ci95_low_m = lower - step;
  fit.ci95_high_m = upper + step;
  return fit;
}

double OffsetGuess(const std::vector<const CalibrationSample*>& samples, RangingMode mode) {
  std::vector<double> excess;
  excess.reserve(samples.size());
  const OneSidedModelParams paper;
  for (const CalibrationSample* sample : samples) {
    // One-sided ranges run long by the paper's mean ratio; two-sided ones by little.
    const double expected = mode == RangingMode::kOneSided ? OneSidedMean(paper, sample->distance_m)
                                                           : sample->distance_m;
    excess.push_back(sample->measured_m - expected);
  }
  return Median(std::move(excess));
}

// Negative log-likelihoods of sets of samples (clusters, points), tabulated on a grid of offsets
// around a centre, so that a fit on any union of them, with multiplicities, is a weighted sum of
// curves and an argmin instead of a search over every sample again.
class TabulatedNll {
 public:
  TabulatedNll(size_t sets, double centre_m, double span_m, double step_m)
      : first_m_(centre_m - span_m),
        step_m_(step_m),
        size_(static_cast<size_t>(std::lround(2.0 * span_m / step_m)) + 1),
        curves_(sets * size_, 0.0) {}

  void Add(size_t set, const CalibrationSample& sample, const ObservationModel& model) {
    double* curve = &curves_[set * size_];
    for (size_t j = 0; j < size_; ++j) {
      curve[j] -= std::log(model.Density(sample.measured_m - OffsetAt(j), sample.distance_m));
    }
  }
  // total += weight x the set's curve
  void Accumulate(size_t set, double weight, std::vector<double>& total) const {
    const double* curve = &curves_[set * size_];
    for (size_t j = 0; j < size_; ++j) total[j] += weight * curve[j];
  }
  std::vector<double> Zero() const { return std::vector<double>(size_, 0.0); }
  double MostLikely(const std::vector<double>& total) const {
    return OffsetAt(
        static_cast<size_t>(std::min_element(total.begin(), total.end()) - total.begin()));
  }

 private:
  double OffsetAt(size_t j) const { return first_m_ + step_m_ * static_cast<double>(j); }

  double first_m_, step_m_;
  size_t size_;
  std::vector<double> curves_;  // sets x size_
};

constexpr double kGridStepM = 0.05;       // resolution of the tabulated fits
constexpr double kBootstrapSpanM = 10.0;  // offsets searched around the fit

// Percentile interval of a bootstrap over clusters: each draw resamples the clusters with
// replacement and takes the most likely offset on a grid around the fit. Empty when there are
// too few clusters to resample.
std::optional<std::pair<double, double>> ClusterBootstrapInterval(
    const std::vector<const CalibrationSample*>& samples, const ObservationModel& model,
    double fit_m, int draws, SplitMix64& random) {
  constexpr size_t kMinClusters = 5;
  std::map<int64_t, size_t> index;
  for (const CalibrationSample* sample : samples) index.emplace(sample->cluster, index.size());
  if (draws <= 0 || index.size() < kMinClusters) return std::nullopt;
  TabulatedNll nll(index.size(), fit_m, kBootstrapSpanM, kGridStepM);
  for (const CalibrationSample* sample : samples) nll.Add(index[sample->cluster], *sample, model);
  std::vector<double> best_m;
  std::vector<int> weight(index.size());
  for (int draw = 0; draw < draws; ++draw) {
    std::fill(weight.begin(), weight.end(), 0);
    for (size_t i = 0; i < index.size(); ++i) ++weight[random.Next() % index.size()];
    std::vector<double> total = nll.Zero();
    for (size_t c = 0; c < index.size(); ++c) {
      if (weight[c] > 0) nll.Accumulate(c, weight[c], total);
    }
    best_m.push_back(nll.MostLikely(total));
  }
  std::sort(best_m.begin(), best_m.end());
  return std::make_pair(PercentileOfSorted(best_m, 0.025), PercentileOfSorted(best_m, 0.975));
}

size_t CountClusters(const std::vector<const CalibrationSample*>& samples) {
  std::set<int64_t> clusters;
  for (const CalibrationSample* sample : samples) clusters.insert(sample->cluster);
  return clusters.size();
}

// Samples of one AP near one place: (group, AP, kClusterCellM cell, level) packed into one number.
int64_t ClusterOf(int group, size_t ap_index, const Eigen::Vector3d& device_m, int level) {
  const auto cell = [](double v_m) {
    return std::clamp<int64_t>(static_cast<int64_t>(std::floor(v_m / kClusterCellM)) + 32768, 0,
                               65535);
  };
  return ((((static_cast<int64_t>(group) * 4096 + static_cast<int64_t>(ap_index)) * 65536 +
            cell(device_m.x())) *
               65536 +
           cell(device_m.y())) *
          256) +
         (level & 255);
}

}  // namespace

int KnownPointIndex::Of(const Eigen::Vector3d& position_m, int level) {
  const auto cm = [](double v_m) { return std::lround(v_m * 100.0); };
  const auto key =
      std::make_tuple(cm(position_m.x()), cm(position_m.y()), cm(position_m.z()), level);
  return points_.emplace(key, static_cast<int>(points_.size())).first->second;
}

std::map<MacAddress, size_t> ApIndexByBssid(const Site& site) {
  std::map<MacAddress, size_t> aps;
  for (size_t i = 0; i < site.aps.size(); ++i) {
    for (const MacAddress& bssid : site.aps[i].bssids) aps[bssid] = i;
  }
  return aps;
}

Eigen::Vector3d DeviceAtTruth(const Site& site, const TruthEvent& truth, double device_height_m) {
  return {truth.position.x(), truth.position.y(),
          site.AbsoluteZ(truth.level, truth.has_z ? truth.position.z() : device_height_m)};
}

std::vector<CalibrationSample> CollectCalibrationSamples(const Site& site, const Replay& replay,
                                                         double device_height_m, int group,
                                                         KnownPointIndex* points) {
  KnownPointIndex own_points;
  if (!points) points = &own_points;
  std::vector<CalibrationSample> samples;
  const TruthTrack truth(replay.truth);
  const std::map<MacAddress, size_t> aps = ApIndexByBssid(site);
  for (const RangeEvent& event : replay.ranges) {
    const std::optional<TruthEvent> where = truth.TruthAt(event.t_s);
    if (!where) continue;
    const Eigen::Vector3d device = DeviceAtTruth(site, *where, device_height_m);
    for (const RangeResult& result : event.results) {
      if (result.status != RangeStatus::kSuccess) continue;
      auto it = aps.find(result.bssid);
      const std::optional<SubBand> band = SubBandFromFrequency(result.freq_mhz);
      if (it == aps.end() || !band) continue;
      const SiteAp& ap = site.aps[it->second];
      const Eigen::Vector3d ap_m(ap.position.x(), ap.position.y(),
                                 site.AbsoluteZ(ap.level, ap.position.z()));
      samples.push_back({{result.bssid.oui(), *band, result.mode},
                         result.dist_m,
                         (ap_m - device).norm(),
                         group,
                         points->Of({where->position.x(), where->position.y(),
                                     where->has_z ? where->position.z() : device_height_m},
                                    where->level),
                         ClusterOf(group, it->second, device, where->level)});
    }
  }
  return samples;
}

std::vector<OffsetFit> FitOffsets(const std::vector<CalibrationSample>& samples,
                                  const ObservationModel& one_sided,
                                  const ObservationModel& two_sided, int bootstrap_draws,
                                  uint64_t seed) {
  std::vector<OffsetFit> fits;
  SplitMix64 random(seed);
  for (const auto& [group_key, group_samples] : GroupSamples(samples)) {
    const auto& [group, key] = group_key;
    const ObservationModel& model = key.mode == RangingMode::kOneSided ? one_sided : two_sided;
    OffsetFit fit = FitOneOffset(group_samples, model, OffsetGuess(group_samples, key.mode));
    fit.key = key;
    fit.group = group;
    fit.clusters = CountClusters(group_samples);
    if (const auto interval =
            ClusterBootstrapInterval(group_samples, model, fit.offset_m, bootstrap_draws, random)) {
      fit.ci95_low_m = std::min(fit.ci95_low_m, interval->first);
      fit.ci95_high_m = std::max(fit.ci95_high_m, interval->second);
    }
    fits.push_back(fit);
  }
  return fits;
}

std::vector<PointsNeeded> PointsToTolerance(const std::vector<CalibrationSample>& samples,
                                            const ObservationModel& one_sided,
                                            const ObservationModel& two_sided, double tolerance_m,
                                            int orderings, uint64_t seed) {
  std::vector<PointsNeeded> report;
  SplitMix64 random(seed);
  for (const auto& [group_key, group_samples] : GroupSamples(samples)) {
    const auto& [group, key] = group_key;
    const ObservationModel& model = key.mode == RangingMode::kOneSided ? one_sided : two_sided;
    std::map<int, size_t> slot;  // point -> its curve
    for (const CalibrationSample* sample : group_samples) slot.emplace(sample->point, slot.size());
    std::vector<int> point_ids;
    for (const auto& [point, unused] : slot) point_ids.push_back(point);
    const double guess_m = OffsetGuess(group_samples, key.mode);
    // Each point's likelihood is tabulated once around the all-points fit; a subset's fit is
    // then the argmin of a running sum.
    TabulatedNll nll(point_ids.size(), MostLikelyOffset(group_samples, model, guess_m),
                     kOffsetSearchSpanM, kGridStepM);
    for (const CalibrationSample* sample : group_samples)
      nll.Add(slot[sample->point], *sample, model);
    std::vector<double> all = nll.Zero();
    for (size_t i = 0; i < point_ids.size(); ++i) nll.Accumulate(i, 1.0, all);
    const double all_m = nll.MostLikely(all);
    std::vector<size_t> schedule;
    for (size_t k = 1; k < point_ids.size(); k = std::max(k + 1, k * 5 / 4)) schedule.push_back(k);
    schedule.push_back(point_ids.size());

    std::vector<size_t> needed;  // per order; 0 never settled
    for (int order = 0; order < std::max(orderings, 1); ++order) {
      for (size_t i = point_ids.size(); i > 1; --i) {
        std::swap(point_ids[i - 1], point_ids[random.Next() % i]);
      }
      size_t settled_at = 0;
      std::vector<double> subset = nll.Zero();
      size_t taken = 0;
      for (size_t k : schedule) {
        for (; taken < k; ++taken) nll.Accumulate(slot[point_ids[taken]], 1.0, subset);
        const bool within = std::fabs(nll.MostLikely(subset) - all_m) <= tolerance_m;
        if (!within)
          settled_at = 0;
        else if (settled_at == 0)
          settled_at = k;
      }
      needed.push_back(settled_at);
    }
    PointsNeeded entry;
    entry.key = key;
    entry.group = group;
    entry.points = point_ids.size();
    const bool all_settled = std::find(needed.begin(), needed.end(), 0) == needed.end();
    std::sort(needed.begin(), needed.end(),
              [](size_t a, size_t b) { return (a == 0 ? SIZE_MAX : a) < (b == 0 ? SIZE_MAX : b); });
    entry.median_needed = needed[needed.size() / 2];
    entry.worst_needed = all_settled ? needed.back() : 0;
    report.push_back(entry);
  }
  return report;
}

std::vector<OffsetFit> MedianOffsets(const std::vector<CalibrationSample>& samples) {
  std::vector<OffsetFit> fits;
  for (const auto& [group_key, group_samples] : GroupSamples(samples)) {
    std::vector<double> excess;
    for (const CalibrationSample* sample : group_samples) {
      excess.push_back(sample->measured_m - sample->distance_m);
    }
    std::sort(excess.begin(), excess.end());
    OffsetFit fit;
    fit.group = group_key.first;
    fit.key = group_key.second;
    fit.n = excess.size();
    fit.clusters = CountClusters(group_samples);
    fit.offset_m = PercentileOfSorted(excess, 0.5);
    // Ranks n/2 -+ 1.96 sqrt(n)/2 bound the median with 95% confidence.
    const double half_width = 0.98 * std::sqrt(static_cast<double>(fit.n));
    const double middle = 0.5 * static_cast<double>(fit.n - 1);
    const auto rank = [&](double r) {
      return excess[static_cast<size_t>(std::clamp(r, 0.0, static_cast<double>(fit.n - 1)))];
    };
    fit.ci95_low_m = rank(middle - half_width);
    fit.ci95_high_m = rank(middle + half_width);
    fits.push_back(fit);
  }
  return fits;
}

namespace {

// The fit keeps soft_m at or below this: beyond it the model is additive over any indoor range.
constexpr double kMaxSoftM = 20.0;

// Nelder-Mead on the shape and every group's offset together (they are strongly coupled: a larger
// offset trades against a larger ratio), restarted until it stops improving; then each offset is
// polished and given its interval by a one-dimensional fit.
TwoSidedModelFit FitFromStart(const SampleGroups& groups, size_t count,
                              const TwoSidedModelParams& start) {
  // Parameters: log(ratio_right - ratio_left), log width_left, log width_right, log soft_m,
  // logit(outlier weight / 0.5), then one offset per group. ratio_left stays where the caller put
  // it (1: the corrected range is rarely below the distance, Horn's lower bound); fitting it too
  // would leave a ridge along which offset and ratio trade off and the offset means nothing.
  auto to_params = [&start](const Eigen::VectorXd& v) {
    TwoSidedModelParams params = start;
    params.ratio_right = start.ratio_left + std::exp(v[0]);
    params.width_left = std::exp(v[1]);
    params.width_right = std::exp(v[2]);
    params.soft_m = std::exp(v[3]);
    params.outliers.weight = 0.5 / (1.0 + std::exp(-v[4]));
    return params;
  };
  const int shape_size = 5;
  Eigen::VectorXd v(shape_size + static_cast<int>(groups.size()));
  const double weight = std::clamp(start.outliers.weight, 1e-4, 0.49);
  v.head(shape_size) << std::log(std::max(1e-3, start.ratio_right - start.ratio_left)),
      std::log(start.width_left), std::log(start.width_right),
      std::log(std::clamp(start.soft_m, 0.05, kMaxSoftM)), std::log(weight / (0.5 - weight));
  int index = shape_size;
  for (const auto& [key, group] : groups) v[index++] = OffsetGuess(group, RangingMode::kTwoSided);
  auto nll = [&](const Eigen::VectorXd& x) {
    const TwoSidedModelParams params = to_params(x);
    if (!params.Validate() || params.width_left > 1.0 || params.width_right > 2.0 ||
        params.soft_m > kMaxSoftM) {
      return HUGE_VAL;
    }
    const TwoSidedRatioModel model(params);
    double total = 0.0;
    int i = shape_size;
    for (const auto& [key, group] : groups) total += NegativeLogLikelihood(group, model, x[i++]);
    return total;
  };
  Eigen::VectorXd step = Eigen::VectorXd::Constant(v.size(), 0.3);
  step[4] = 0.5;
  TwoSidedModelFit fit;
  double previous = INFINITY;
  for (int restart = 0; restart < 4; ++restart) {
    const NelderMeadResult result = MinimizeNelderMead(nll, v, step, {3000, 1e-10});
    v = result.x;
    fit.evaluations += result.evaluations;
    if (previous - result.value < 1e-7 * std::fabs(result.value)) break;
    previous = result.value;
  }
  fit.params = to_params(v);
  const TwoSidedRatioModel model(fit.params);
  double total = 0.0;
  index = shape_size;
  for (const auto& [key, group] : groups) {
    OffsetFit offset = FitOneOffset(group, model, v[index++]);
    offset.group = key.first;
    offset.key = key.second;
    total += NegativeLogLikelihood(group, model, offset.offset_m);
    fit.offsets.push_back(offset);
  }
  fit.mean_log_likelihood = -total / static_cast<double>(count);
  fit.samples = count;
  return fit;
}

}  // namespace

Result<TwoSidedModelFit> FitTwoSidedModel(const std::vector<CalibrationSample>& samples,
                                          const TwoSidedModelParams& start) {
  RTTLOC_RETURN_IF_ERROR(start.Validate());
  const SampleGroups groups = GroupSamples(samples, RangingMode::kTwoSided);
  size_t count = 0;
  for (const auto& [key, group] : groups) count += group.size();
  if (count < 200) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "need at least 200 two-sided ranges with truth to fit the model, have " +
                         std::to_string(count));
  }
  // The likelihood has separate basins for ratio-like (small soft_m) and additive (large soft_m)
  // errors: start in each, and from the caller's parameters, and keep the best.
  TwoSidedModelParams ratio_like = start, additive = start;
  ratio_like.width_left = 0.02, ratio_like.ratio_right = start.ratio_left + 0.15;
  ratio_like.width_right = 0.08, ratio_like.soft_m = 0.5, ratio_like.outliers.weight = 0.02;
  additive = ratio_like;
  additive.soft_m = kMaxSoftM / 2;
  std::optional<TwoSidedModelFit> best;
  int evaluations = 0;
  for (const TwoSidedModelParams& from : {start, ratio_like, additive}) {
    TwoSidedModelFit fit = FitFromStart(groups, count, from);
    evaluations += fit.evaluations;
    if (!best || fit.mean_log_likelihood > best->mean_log_likelihood) best = std::move(fit);
  }
  best->evaluations = evaluations;
  return *best;
}

}  // namespace rttloc::core
