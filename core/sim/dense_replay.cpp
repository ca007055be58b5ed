#include "core/sim/dense_replay.h"

#include <string>

#include "core/band.h"
#include "core/replay.h"
#include "core/sim/walker.h"

namespace rttloc::core {

Result<DenseReplayStats> WriteDenseReplay(const SimWorld& world, const DenseReplayOptions& options,
                                          std::ostream& out) {
  if (!(options.seconds > 0.0 && options.seconds <= 7 * 86400.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "seconds: want 0 < s <= 604800");
  }
  if (options.walk < 1) return MakeError(ErrorCode::kInvalidArgument, "walk: want 1 or more");
  if (options.burst_size < 1 || options.burst_size > 31) {
    return MakeError(ErrorCode::kInvalidArgument, "burst size: want 1..31");
  }
  if (!(options.range_period_s >= 0.01)) {
    return MakeError(ErrorCode::kInvalidArgument, "range period: want at least 0.01 s");
  }
  const Scenario& scenario = world.scenario();
  const uint64_t walk_seed = MixSeed(options.seed, static_cast<uint64_t>(options.walk));
  Walker walker(scenario.walk_graph, scenario.walker, MixSeed(walk_seed, 1));
  Rng range_rng(MixSeed(walk_seed, 2));
  Rng scan_rng(MixSeed(walk_seed, 3));
  const bool responders = options.mode == RangingMode::kTwoSided;

  ReplayWriter writer(out);
  ReplayHeader header;
  header.site = options.site_file;
  header.source = "rttloc simulate: scenario " + scenario.name + ", seed " +
                  std::to_string(options.seed) + ", walk " + std::to_string(options.walk) + ", " +
                  std::string(RangingModeName(options.mode)) +
                  (options.mode == RangingMode::kOneSided
                       ? "; simulated to Horn 2022 Figures 3-5 statistics, not recorded data"
                       : "; simulated two-sided ratios (flat top 1.07-1.17), not recorded data");
  writer.WriteHeader(header);

  DenseReplayStats stats;
  double next_scan_s = 0.0;
  const long ticks = static_cast<long>(options.seconds / options.range_period_s + 1e-9);
  for (long tick = 1; tick <= ticks; ++tick) {
    const double t_s = tick * options.range_period_s;
    while (next_scan_s <= t_s) {
      ScanEvent scan;
      scan.t_s = next_scan_s;
      scan.bss = world.Scan(walker.PositionAt(next_scan_s), responders, scan_rng);
      writer.Write(scan);
      ++stats.scans;
      next_scan_s += scan_rng.Uniform(2.5, 3.5);
    }
    const Eigen::Vector2d xy = walker.PositionAt(t_s);
    RangeEvent event;
    event.t_s = t_s;
    for (size_t ap = 0; ap < scenario.aps.size(); ++ap) {
      for (size_t r = 0; r < scenario.aps[ap].radios.size(); ++r) {
        const ApRadio& radio = scenario.aps[ap].radios[r];
        const auto sub_band = SubBandFromFrequency(radio.freq_mhz);
        if (!sub_band || IsDfs(*sub_band)) continue;
        const LinkState link = world.Link(static_cast<int>(ap), static_cast<int>(r), xy);
        const BurstOutcome burst =
            world.Burst(link, options.mode, radio.bw_mhz, options.burst_size, range_rng);
        if (burst.successes == 0) continue;
        for (size_t slot = 0; slot < radio.bssids.size(); ++slot) {
          const BssidRef ref{static_cast<int>(ap), static_cast<int>(r), static_cast<int>(slot)};
          event.results.push_back(
              world.ResultFor(ref, burst, options.mode, radio.bw_mhz, range_rng));
        }
      }
    }
    stats.results += static_cast<long>(event.results.size());
    writer.Write(event);
    ++stats.ranges;
    TruthEvent truth;
    truth.t_s = t_s;
    truth.position = world.DevicePosition(xy);
    truth.position.z() = scenario.device_height_m;
    truth.level = scenario.level;
    writer.Write(truth);
    walker.ForgetBefore(t_s - 60.0);
  }
  if (!out) return MakeError(ErrorCode::kIo, "writing the replay failed");
  return stats;
}

}  // namespace rttloc::core
