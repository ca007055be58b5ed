// Accuracy evaluation: error and latency statistics, truth lookup from a replay's truth lines, and
// the JSON object `rttloc evaluate --json` prints (DESIGN.md sec. 5).
//
// Percentiles interpolate linearly between order statistics (Hyndman & Fan type 7, NumPy's default
// "linear"): for sorted x_0..x_{n-1}, P(q) = x_k + f (x_{k+1} - x_k) with h = (n - 1) q, k =
// floor(h), f = h - k. So P(0.5) is the usual median, P(0) the minimum and P(1) the maximum.
#ifndef RTTLOC_CORE_EVALUATION_H_
#define RTTLOC_CORE_EVALUATION_H_

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "core/radio.h"
#include "core/ranging.h"

namespace rttloc::core {

// What a statistic of an empty list reads.
inline constexpr double kMissingStat = std::numeric_limits<double>::quiet_NaN();

// Type-7 percentile of an ascending, non-empty list; q in [0, 1] (clamped).
double PercentileOfSorted(const std::vector<double>& sorted, double q);
// P(0.5) of a list in any order (the mean of the two middle values of an even count); NaN when
// empty.
double Median(std::vector<double> values);

struct ErrorStats {
  size_t count = 0;
  // Metres; NaN when count is 0.
  double median = kMissingStat, p90 = kMissingStat, p95 = kMissingStat, rms = kMissingStat,
         max = kMissingStat, mean = kMissingStat;
};
// Non-finite values are not errors anyone measured: they are left out (and not counted).
ErrorStats ComputeErrorStats(std::vector<double> errors);

struct LatencyStats {
  size_t count = 0;
  // The input's unit (update_ms: milliseconds); NaN when count is 0.
  double median = kMissingStat, p99 = kMissingStat, max = kMissingStat;
};
// Non-finite values are left out, as in ComputeErrorStats.
LatencyStats ComputeLatencyStats(std::vector<double> values);

// Horizontal (x-y) distance between an estimate and the truth; the level is the caller's business.
double HorizontalErrorM(const Eigen::Vector2d& estimate_m, const TruthEvent& truth);

// Truth at any time from a replay's truth samples. Between two samples at most max_gap_s apart and
// on the same level the position is interpolated linearly (the result's t_s is the query time);
// otherwise the nearest sample within max_gap_s / 2 is returned as recorded (its own t_s);
// otherwise nullopt. Samples with a non-finite time or position are ignored; a negative or NaN
// max_gap_s counts as 0 (exact times only).
class TruthTrack : public TruthSource {
 public:
  explicit TruthTrack(std::vector<TruthEvent> samples, double max_gap_s = 2.0);
  std::optional<TruthEvent> TruthAt(double t_s) const override;

  size_t size() const { return samples_.size(); }
  double max_gap_s() const { return max_gap_s_; }

 private:
  std::vector<TruthEvent> samples_;  // sorted by t_s (stable: equal times keep file order)
  double max_gap_s_;
};

// The DESIGN.md sec. 5 object:
//   {"fixes": N, "error_m": {"median", "p90", "p95", "rms", "max"}, "update_ms": {"median", "p99",
//   "max"}}
// with N = error.count and every NaN written as null. Callers may add keys.
nlohmann::json EvaluationJson(const ErrorStats& error, const LatencyStats& update_ms);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_EVALUATION_H_
