#include "core/sim/dense_replay.h"

#include <algorithm>
#include <string>

#include "core/band.h"
#include "core/replay.h"
#include "core/sim/walker.h"

namespace rttloc::core {

Result<DenseReplayStats> WriteDenseReplay(const SimWorld& world, const DenseReplayOptions& options,
                                          std::ostream& out) {
  for (const SurveyStop& stop : options.stops) {
    if (!(stop.dwell_s >= options.range_period_s && stop.dwell_s <= 86400.0)) {
      return MakeError(ErrorCode::kInvalidArgument, "survey dwell: want one range period to 1 day");
    }
  }
  if (options.stops.empty() && !(options.seconds > 0.0 && options.seconds <= 7 * 86400.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "seconds: want 0 < s <= 604800");
  }
  if (options.walk < 1) return MakeError(ErrorCode::kInvalidArgument, "walk: want 1 or more");
  if (options.burst_size < 1 || options.burst_size > 31) {
    return MakeError(ErrorCode::kInvalidArgument, "burst size: want 1..31");
  }
  if (!(options.range_period_s >= 0.01 && options.range_period_s <= 60.0)) {
    return MakeError(ErrorCode::kInvalidArgument, "range period: want 0.01 to 60 s");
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
  header.source =
      "rttloc simulate: scenario " + scenario.name + ", seed " + std::to_string(options.seed) +
      (options.stops.empty() ? ", walk " + std::to_string(options.walk)
                             : ", survey of " + std::to_string(options.stops.size()) + " stops") +
      ", " + std::string(RangingModeName(options.mode)) +
      (options.mode == RangingMode::kOneSided
           ? "; simulated to Horn 2022 Figures 3-5 statistics, not recorded data"
           : "; simulated two-sided ratios (flat top 1.07-1.17), not recorded data");
  writer.WriteHeader(header);

  // Where the device is at t: walking, or standing at the survey stop that covers t.
  struct Placement {
    Eigen::Vector2d xy;
    Eigen::Vector3d device_m;  // absolute
    double height_m;           // above the floor
    int at_ap;
  };
  std::vector<double> stop_end_s;
  double survey_s = 0.0;
  for (const SurveyStop& stop : options.stops) stop_end_s.push_back(survey_s += stop.dwell_s);
  size_t stop_index = 0;
  auto place = [&](double t_s) -> Placement {
    if (options.stops.empty()) {
      const Eigen::Vector2d xy = walker.PositionAt(t_s);
      return {xy, world.DevicePosition(xy), scenario.device_height_m, -1};
    }
    while (stop_index + 1 < options.stops.size() && t_s > stop_end_s[stop_index] + 1e-9)
      ++stop_index;
    const SurveyStop& stop = options.stops[stop_index];
    const Eigen::Vector3d device(stop.xy.x(), stop.xy.y(),
                                 scenario.site.AbsoluteZ(scenario.level, stop.height_m));
    return {stop.xy, device, stop.height_m, stop.at_ap};
  };
  const double seconds = options.stops.empty() ? options.seconds : survey_s;

  DenseReplayStats stats;
  double next_scan_s = 0.0;
  const long ticks = static_cast<long>(seconds / options.range_period_s + 1e-9);
  for (long tick = 1; tick <= ticks; ++tick) {
    const double t_s = tick * options.range_period_s;
    const Placement here = place(t_s);
    while (next_scan_s <= t_s) {
      ScanEvent scan;
      scan.t_s = next_scan_s;
      scan.bss = world.Scan(options.stops.empty() ? walker.PositionAt(next_scan_s) : here.xy,
                            responders, scan_rng);
      writer.Write(scan);
      ++stats.scans;
      next_scan_s += scan_rng.Uniform(2.5, 3.5);
    }
    RangeEvent event;
    event.t_s = t_s;
    for (size_t ap = 0; ap < scenario.aps.size(); ++ap) {
      if (static_cast<int>(ap) == here.at_ap) continue;
      for (size_t r = 0; r < scenario.aps[ap].radios.size(); ++r) {
        const ApRadio& radio = scenario.aps[ap].radios[r];
        const auto sub_band = SubBandFromFrequency(radio.freq_mhz);
        if (!sub_band || IsDfs(*sub_band)) continue;
        const LinkState link =
            world.LinkFrom(static_cast<int>(ap), static_cast<int>(r), here.device_m);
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
    truth.position = Eigen::Vector3d(here.xy.x(), here.xy.y(), here.height_m);
    truth.has_z = true;
    truth.level = scenario.level;
    writer.Write(truth);
    if (options.stops.empty()) walker.ForgetBefore(t_s - 60.0);
  }
  if (!out) return MakeError(ErrorCode::kIo, "writing the replay failed");
  return stats;
}

std::vector<SurveyStop> KnownPointStops(const Scenario& scenario, int count, uint64_t seed,
                                        double dwell_s) {
  std::vector<int> order(scenario.site.known_points.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  Rng rng(MixSeed(seed, 0x5u));
  // Fisher-Yates on our own generator, so the choice is the same on every platform.
  for (size_t i = order.size(); i > 1; --i) {
    std::swap(order[i - 1], order[rng.UniformInt(static_cast<int>(i))]);
  }
  order.resize(std::min(order.size(), static_cast<size_t>(std::max(count, 0))));
  std::vector<SurveyStop> stops;
  for (int index : order) {
    const KnownPoint& point = scenario.site.known_points[index];
    stops.push_back({point.position, scenario.device_height_m, dwell_s, -1});
  }
  return stops;
}

std::vector<SurveyStop> ApStops(const Scenario& scenario, double dwell_s) {
  std::vector<SurveyStop> stops;
  for (size_t ap = 0; ap < scenario.site.aps.size(); ++ap) {
    const SiteAp& site_ap = scenario.site.aps[ap];
    if (site_ap.level != scenario.level) continue;
    stops.push_back(
        {site_ap.position.head<2>(), site_ap.position.z(), dwell_s, static_cast<int>(ap)});
  }
  return stops;
}

}  // namespace rttloc::core
