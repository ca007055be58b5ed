#include "core/sim/range_stats.h"

#include <cmath>
#include <unordered_map>

#include "core/band.h"
#include "core/offsets.h"

namespace rttloc::core {

std::vector<RangeSample> RangeSamplesFromReplay(const Site& site, const Replay& replay,
                                                RangingMode mode) {
  std::unordered_map<MacAddress, Eigen::Vector3d, MacHash> positions;
  for (const SiteAp& ap : site.aps) {
    const Eigen::Vector3d position(ap.position.x(), ap.position.y(),
                                   site.AbsoluteZ(ap.level, ap.position.z()));
    for (const MacAddress& bssid : ap.bssids) positions[bssid] = position;
  }
  const OffsetTable offsets(site.offsets);
  std::vector<RangeSample> samples;
  size_t truth = 0;
  for (const RangeEvent& event : replay.ranges) {
    while (truth < replay.truth.size() && replay.truth[truth].t_s < event.t_s) ++truth;
    if (truth >= replay.truth.size() || replay.truth[truth].t_s != event.t_s) continue;
    const TruthEvent& where = replay.truth[truth];
    const Eigen::Vector3d device(where.position.x(), where.position.y(),
                                 site.AbsoluteZ(where.level, where.position.z()));
    for (const RangeResult& result : event.results) {
      if (result.status != RangeStatus::kSuccess || result.mode != mode) continue;
      auto position = positions.find(result.bssid);
      const auto sub_band = SubBandFromFrequency(result.freq_mhz);
      if (position == positions.end() || !sub_band) continue;
      const auto offset = offsets.Find({result.bssid.oui(), *sub_band, mode});
      if (!offset) continue;
      samples.push_back({(position->second - device).norm(), result.dist_m - *offset});
    }
  }
  return samples;
}

std::vector<DistanceBin> BinByDistance(const std::vector<RangeSample>& samples,
                                       const std::vector<double>& edges_m,
                                       const OneSidedRangeParams& params) {
  std::vector<DistanceBin> bins;
  for (size_t b = 0; b + 1 < edges_m.size(); ++b) {
    DistanceBin bin;
    bin.lo_m = edges_m[b];
    bin.hi_m = edges_m[b + 1];
    double sum_x = 0, sum_ratio = 0, sum_eq2 = 0, sum_res = 0, sum_res2 = 0, sum_var = 0;
    int below = 0;
    for (const RangeSample& s : samples) {
      if (s.distance_m < bin.lo_m || s.distance_m >= bin.hi_m || s.distance_m <= 0.0) continue;
      const double mu = PaperOneSidedMeanM(params, s.distance_m);
      const double sigma = PaperOneSidedSdM(params, s.distance_m);
      ++bin.count;
      sum_x += s.distance_m;
      sum_ratio += s.range_m / s.distance_m;
      sum_eq2 += mu / s.distance_m;
      sum_res += s.range_m - mu;
      sum_res2 += (s.range_m - mu) * (s.range_m - mu);
      sum_var += sigma * sigma;
      below += s.range_m < s.distance_m ? 1 : 0;
    }
    if (bin.count < 2) continue;
    const double n = bin.count;
    bin.mean_distance_m = sum_x / n;
    bin.mean_ratio = sum_ratio / n;
    bin.eq2_ratio = sum_eq2 / n;
    bin.sd_m = std::sqrt(std::max(sum_res2 - sum_res * sum_res / n, 0.0) / (n - 1));
    bin.eq3_sd_m = std::sqrt(sum_var / n);
    bin.below_one = below / n;
    bins.push_back(bin);
  }
  return bins;
}

}  // namespace rttloc::core
