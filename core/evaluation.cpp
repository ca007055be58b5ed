#include "core/evaluation.h"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace rttloc::core {
namespace {

// Sorted finite values only: NaN would break the sort's ordering.
std::vector<double> SortedFinite(std::vector<double> values) {
  values.erase(
      std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }),
      values.end());
  std::sort(values.begin(), values.end());
  return values;
}

nlohmann::json NumberOrNull(double value) {
  if (!std::isfinite(value)) return nullptr;
  return value;
}

bool Usable(const TruthEvent& sample) {
  return std::isfinite(sample.t_s) && sample.position.allFinite();
}

}  // namespace

double PercentileOfSorted(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return kMissingStat;
  if (std::isnan(q)) return kMissingStat;
  q = std::clamp(q, 0.0, 1.0);
  const double h = static_cast<double>(sorted.size() - 1) * q;
  const size_t k = static_cast<size_t>(std::floor(h));
  if (k + 1 >= sorted.size()) return sorted.back();
  const double f = h - static_cast<double>(k);
  return sorted[k] + f * (sorted[k + 1] - sorted[k]);
}

double Median(std::vector<double> values) {
  if (values.empty()) return kMissingStat;
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  if (values.size() % 2 == 1) return *mid;
  return 0.5 * (*std::max_element(values.begin(), mid) + *mid);
}

ErrorStats ComputeErrorStats(std::vector<double> errors) {
  const std::vector<double> sorted = SortedFinite(std::move(errors));
  ErrorStats stats;
  stats.count = sorted.size();
  if (sorted.empty()) return stats;
  double sum = 0.0, square_sum = 0.0;
  for (double e : sorted) {
    sum += e;
    square_sum += e * e;
  }
  const double n = static_cast<double>(sorted.size());
  stats.median = PercentileOfSorted(sorted, 0.5);
  stats.p90 = PercentileOfSorted(sorted, 0.9);
  stats.p95 = PercentileOfSorted(sorted, 0.95);
  stats.rms = std::sqrt(square_sum / n);
  stats.max = sorted.back();
  stats.mean = sum / n;
  return stats;
}

LatencyStats ComputeLatencyStats(std::vector<double> values) {
  const std::vector<double> sorted = SortedFinite(std::move(values));
  LatencyStats stats;
  stats.count = sorted.size();
  if (sorted.empty()) return stats;
  stats.median = PercentileOfSorted(sorted, 0.5);
  stats.p99 = PercentileOfSorted(sorted, 0.99);
  stats.max = sorted.back();
  return stats;
}

double HorizontalErrorM(const Eigen::Vector2d& estimate_m, const TruthEvent& truth) {
  return (estimate_m - truth.position.head<2>()).norm();
}

TruthTrack::TruthTrack(std::vector<TruthEvent> samples, double max_gap_s)
    : max_gap_s_(max_gap_s >= 0.0 ? max_gap_s : 0.0) {
  samples.erase(std::remove_if(samples.begin(), samples.end(),
                               [](const TruthEvent& s) { return !Usable(s); }),
                samples.end());
  std::stable_sort(samples.begin(), samples.end(),
                   [](const TruthEvent& a, const TruthEvent& b) { return a.t_s < b.t_s; });
  samples_ = std::move(samples);
}

std::optional<TruthEvent> TruthTrack::TruthAt(double t_s) const {
  if (samples_.empty() || !std::isfinite(t_s)) return std::nullopt;
  const auto next =
      std::lower_bound(samples_.begin(), samples_.end(), t_s,
                       [](const TruthEvent& sample, double t) { return sample.t_s < t; });
  if (next != samples_.end() && next->t_s == t_s) return *next;
  const TruthEvent* after = next != samples_.end() ? &*next : nullptr;
  const TruthEvent* before = next != samples_.begin() ? &*std::prev(next) : nullptr;

  if (before != nullptr && after != nullptr && before->level == after->level &&
      after->t_s - before->t_s <= max_gap_s_) {
    const double f = (t_s - before->t_s) / (after->t_s - before->t_s);
    TruthEvent truth;
    truth.t_s = t_s;
    truth.level = before->level;
    truth.has_z = before->has_z && after->has_z;
    truth.position = before->position + f * (after->position - before->position);
    return truth;
  }
  const TruthEvent* nearest = nullptr;
  double nearest_gap_s = 0.0;
  for (const TruthEvent* candidate : {before, after}) {
    if (candidate == nullptr) continue;
    const double gap_s = std::fabs(candidate->t_s - t_s);
    if (nearest == nullptr || gap_s < nearest_gap_s) {
      nearest = candidate;
      nearest_gap_s = gap_s;
    }
  }
  if (nearest != nullptr && nearest_gap_s <= 0.5 * max_gap_s_) return *nearest;
  return std::nullopt;
}

nlohmann::json EvaluationJson(const ErrorStats& error, const LatencyStats& update_ms) {
  nlohmann::json out;
  out["fixes"] = error.count;
  out["error_m"] = {{"median", NumberOrNull(error.median)},
                    {"p90", NumberOrNull(error.p90)},
                    {"p95", NumberOrNull(error.p95)},
                    {"rms", NumberOrNull(error.rms)},
                    {"max", NumberOrNull(error.max)}};
  out["update_ms"] = {{"median", NumberOrNull(update_ms.median)},
                      {"p99", NumberOrNull(update_ms.p99)},
                      {"max", NumberOrNull(update_ms.max)}};
  return out;
}

}  // namespace rttloc::core
