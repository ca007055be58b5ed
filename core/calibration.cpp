#include "core/calibration.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/evaluation.h"
#include "core/nelder_mead.h"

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

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return PercentileOfSorted(values, 0.5);
}

// Coarse scan then golden-section refinement: the likelihood may have side bumps from outliers.
OffsetFit FitOneOffset(const std::vector<const CalibrationSample*>& samples,
                       const ObservationModel& model, double guess_m) {
  auto nll = [&](double offset) { return NegativeLogLikelihood(samples, model, offset); };
  const double span_m = 30.0, coarse_m = 0.25;
  double best = guess_m, best_value = nll(guess_m);
  for (double offset = guess_m - span_m; offset <= guess_m + span_m; offset += coarse_m) {
    const double value = nll(offset);
    if (value < best_value) best = offset, best_value = value;
  }
  double low = best - coarse_m, high = best + coarse_m;
  const double ratio = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = high - ratio * (high - low), b = low + ratio * (high - low);
  double value_a = nll(a), value_b = nll(b);
  for (int i = 0; i < 40; ++i) {
    if (value_a < value_b) {
      high = b, b = a, value_b = value_a, a = high - ratio * (high - low), value_a = nll(a);
    } else {
      low = a, a = b, value_a = value_b, b = low + ratio * (high - low), value_b = nll(b);
    }
  }
  OffsetFit fit;
  fit.offset_m = 0.5 * (low + high);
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

}  // namespace

std::vector<CalibrationSample> CollectCalibrationSamples(const Site& site, const Replay& replay,
                                                         double device_height_m, int group) {
  std::vector<CalibrationSample> samples;
  const TruthTrack truth(replay.truth);
  std::map<MacAddress, const SiteAp*> aps;
  for (const SiteAp& ap : site.aps) {
    for (const MacAddress& bssid : ap.bssids) aps[bssid] = &ap;
  }
  for (const RangeEvent& event : replay.ranges) {
    const std::optional<TruthEvent> where = truth.TruthAt(event.t_s);
    if (!where) continue;
    const Eigen::Vector3d device(where->position.x(), where->position.y(),
                                 site.AbsoluteZ(where->level, device_height_m));
    for (const RangeResult& result : event.results) {
      if (result.status != RangeStatus::kSuccess) continue;
      auto it = aps.find(result.bssid);
      const std::optional<SubBand> band = SubBandFromFrequency(result.freq_mhz);
      if (it == aps.end() || !band) continue;
      const SiteAp& ap = *it->second;
      const Eigen::Vector3d ap_m(ap.position.x(), ap.position.y(),
                                 site.AbsoluteZ(ap.level, ap.position.z()));
      samples.push_back(
          {{result.bssid.oui(), *band, result.mode}, result.dist_m, (ap_m - device).norm(), group});
    }
  }
  return samples;
}

std::vector<OffsetFit> FitOffsets(const std::vector<CalibrationSample>& samples,
                                  const ObservationModel& one_sided,
                                  const ObservationModel& two_sided) {
  std::vector<OffsetFit> fits;
  for (const auto& [group_key, group_samples] : GroupSamples(samples)) {
    const auto& [group, key] = group_key;
    const ObservationModel& model = key.mode == RangingMode::kOneSided ? one_sided : two_sided;
    OffsetFit fit = FitOneOffset(group_samples, model, OffsetGuess(group_samples, key.mode));
    fit.key = key;
    fit.group = group;
    fits.push_back(fit);
  }
  return fits;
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

Result<TwoSidedModelFit> FitTwoSidedModel(const std::vector<CalibrationSample>& samples,
                                          const TwoSidedModelParams& start) {
  RTTLOC_RETURN_IF_ERROR(start.Validate());
  SampleGroups groups = GroupSamples(samples, RangingMode::kTwoSided);
  size_t count = 0;
  for (const auto& [key, group] : groups) count += group.size();
  if (count < 200) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "need at least 200 two-sided ranges with truth to fit the model, have " +
                         std::to_string(count));
  }
  // Parameters: ratio_left, log(ratio_right - ratio_left), log width_left, log width_right,
  // log soft_m, logit(outlier weight / 0.5).
  auto to_params = [&start](const Eigen::VectorXd& v) {
    TwoSidedModelParams params = start;
    params.ratio_left = v[0];
    params.ratio_right = v[0] + std::exp(v[1]);
    params.width_left = std::exp(v[2]);
    params.width_right = std::exp(v[3]);
    params.soft_m = std::exp(v[4]);
    params.outliers.weight = 0.5 / (1.0 + std::exp(-v[5]));
    return params;
  };
  Eigen::VectorXd v(6);
  const double weight = std::clamp(start.outliers.weight, 1e-4, 0.49);
  v << start.ratio_left, std::log(std::max(1e-3, start.ratio_right - start.ratio_left)),
      std::log(start.width_left), std::log(start.width_right),
      std::log(std::max(0.05, start.soft_m)), std::log(weight / (0.5 - weight));
  std::map<std::pair<int, OffsetKey>, double> offsets;
  for (const auto& [key, group] : groups) offsets[key] = OffsetGuess(group, RangingMode::kTwoSided);

  TwoSidedModelFit fit;
  double previous = INFINITY;
  for (int round = 0; round < 6; ++round) {
    auto nll = [&](const Eigen::VectorXd& x) {
      const TwoSidedModelParams params = to_params(x);
      if (!params.Validate() || params.width_left > 1.0 || params.width_right > 2.0 ||
          params.soft_m > 20.0) {
        return HUGE_VAL;
      }
      const TwoSidedRatioModel model(params);
      double total = 0.0;
      for (const auto& [key, group] : groups)
        total += NegativeLogLikelihood(group, model, offsets[key]);
      return total;
    };
    Eigen::VectorXd step(6);
    step << 0.05, 0.3, 0.3, 0.3, 0.3, 0.5;
    const NelderMeadResult shape = MinimizeNelderMead(nll, v, step, {1500, 1e-9});
    v = shape.x;
    fit.evaluations += shape.evaluations;
    const TwoSidedRatioModel model(to_params(v));
    fit.offsets.clear();
    for (const auto& [key, group] : groups) {
      OffsetFit offset = FitOneOffset(group, model, offsets[key]);
      offset.group = key.first;
      offset.key = key.second;
      offsets[key] = offset.offset_m;
      fit.offsets.push_back(offset);
    }
    double total = 0.0;
    for (const auto& [key, group] : groups)
      total += NegativeLogLikelihood(group, model, offsets[key]);
    fit.mean_log_likelihood = -total / static_cast<double>(count);
    if (previous - total < 1e-6 * std::fabs(total)) break;
    previous = total;
  }
  fit.params = to_params(v);
  fit.samples = count;
  return fit;
}

}  // namespace rttloc::core
