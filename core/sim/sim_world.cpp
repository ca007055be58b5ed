#include "core/sim/sim_world.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/band.h"

namespace rttloc::core {
namespace {

double Logistic(double u) { return 1.0 / (1.0 + std::exp(-u)); }

// Free-space loss at 1 m: 20 log10(4 pi f / c).
double LossAtOneMetreDb(int freq_mhz) {
  return 20.0 * std::log10(4.0 * std::numbers::pi * freq_mhz * 1e6 / kSpeedOfLightMps);
}

constexpr double kBssidJitterM = 0.02;  // BSSIDs of one radio range alike (Horn 2022 sec. 9)
constexpr double kBssidJitterDb = 0.5;
constexpr double kScanBssJitterDb = 1.0;

}  // namespace

SimWorld::SimWorld(Scenario scenario, uint64_t seed)
    : scenario_(std::move(scenario)),
      obstacles_(scenario_.site, scenario_.level),
      offsets_(scenario_.site.offsets),
      two_sided_(scenario_.two_sided) {
  for (const std::string& kind : obstacles_.kinds()) {
    auto it = scenario_.propagation.obstacle_kinds.find(kind);
    kind_effects_.push_back(it != scenario_.propagation.obstacle_kinds.end() ? it->second
                                                                             : CrossingEffect{});
  }
  Rng rng(MixSeed(seed, 0x776f726c64));  // "world"
  for (size_t ap = 0; ap < scenario_.aps.size(); ++ap) {
    excess_.emplace_back();
    shadow_.emplace_back();
    for (size_t radio = 0; radio < scenario_.aps[ap].radios.size(); ++radio) {
      excess_[ap].emplace_back(rng, scenario_.propagation.excess_correlation_m);
      shadow_[ap].emplace_back(rng, scenario_.propagation.shadow_correlation_m);
      for (size_t slot = 0; slot < scenario_.aps[ap].radios[radio].bssids.size(); ++slot) {
        const int index = scenario_.aps[ap].radios[radio].bssids[slot];
        bssids_[scenario_.site.aps[ap].bssids[index]] = {
            static_cast<int>(ap), static_cast<int>(radio), static_cast<int>(slot)};
      }
    }
  }
}

Eigen::Vector3d SimWorld::DevicePosition(const Eigen::Vector2d& xy) const {
  return {xy.x(), xy.y(), scenario_.site.AbsoluteZ(scenario_.level, scenario_.device_height_m)};
}

LinkState SimWorld::Link(int ap, int radio, const Eigen::Vector2d& xy) const {
  return LinkFrom(ap, radio, DevicePosition(xy));
}

LinkState SimWorld::LinkFrom(int ap, int radio, const Eigen::Vector3d& device) const {
  const Eigen::Vector2d xy = device.head<2>();
  const SiteAp& site_ap = scenario_.site.aps[ap];
  const ApRadio& ap_radio = scenario_.aps[ap].radios[radio];
  const Propagation& propagation = scenario_.propagation;
  const Eigen::Vector3d ap_position(site_ap.position.x(), site_ap.position.y(),
                                    scenario_.site.AbsoluteZ(site_ap.level, site_ap.position.z()));
  LinkState link;
  link.distance_m = (ap_position - device).norm();
  const Crossings crossings = obstacles_.Cross(site_ap.position.head<2>(), xy);
  double loss_db = 0.0;
  for (size_t kind = 0; kind < crossings.obstacle_edges.size(); ++kind) {
    const int edges = crossings.obstacle_edges[kind];
    link.obstacle_edges += edges;
    loss_db += edges * kind_effects_[kind].loss_db;
    link.one_sided_crossing_excess_m += edges * kind_effects_[kind].one_sided_excess_m;
    link.two_sided_crossing_excess_m += edges * kind_effects_[kind].two_sided_excess_m;
  }
  link.wall_crossings = crossings.wall_segments;
  loss_db += crossings.wall_segments * propagation.wall.loss_db;
  link.one_sided_crossing_excess_m += crossings.wall_segments * propagation.wall.one_sided_excess_m;
  link.two_sided_crossing_excess_m += crossings.wall_segments * propagation.wall.two_sided_excess_m;
  loss_db = std::min(loss_db, propagation.max_crossing_loss_db);
  link.rssi_dbm =
      ap_radio.tx_power_dbm - LossAtOneMetreDb(ap_radio.freq_mhz) -
      10.0 * propagation.path_loss_exponent * std::log10(std::max(link.distance_m, 1.0)) - loss_db +
      propagation.shadow_sd_db * shadow_[ap][radio].At(xy);
  link.excess_z = excess_[ap][radio].At(xy);
  return link;
}

double SimWorld::AttemptSuccessProbability(double rssi_dbm) const {
  const Propagation& p = scenario_.propagation;
  return Logistic((rssi_dbm - p.range_mid_dbm) / p.range_width_db);
}

double SimWorld::ScanDetectProbability(double rssi_dbm) const {
  const Propagation& p = scenario_.propagation;
  return Logistic((rssi_dbm - p.scan_detect_mid_dbm) / p.scan_detect_width_db);
}

BurstOutcome SimWorld::Burst(const LinkState& link, RangingMode mode, int bw_mhz, int attempts,
                             Rng& rng) const {
  BurstOutcome burst;
  burst.attempts = attempts;
  burst.rssi_dbm = link.rssi_dbm + rng.Normal(0.0, scenario_.propagation.range_fading_sd_db);
  const double p_success = AttemptSuccessProbability(burst.rssi_dbm);
  for (int i = 0; i < attempts; ++i) burst.successes += rng.Bernoulli(p_success) ? 1 : 0;
  if (burst.successes == 0) return burst;
  double clean_m = 0.0;
  if (mode == RangingMode::kOneSided) {
    clean_m = OneSidedCleanRangeM(scenario_.one_sided, link.distance_m, link.excess_z) +
              link.one_sided_crossing_excess_m;
  } else {
    clean_m = link.distance_m * two_sided_.Ratio(link.excess_z) + link.two_sided_crossing_excess_m;
  }
  const double noise_sd_m = AttemptNoiseSdM(bw_mhz);
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < burst.successes; ++i) {
    const double value = clean_m + rng.Normal(0.0, noise_sd_m);
    sum += value;
    sum2 += value * value;
  }
  const int n = burst.successes;
  burst.range_m = sum / n;
  burst.sd_m =
      n > 1 ? std::sqrt(std::max(sum2 - n * burst.range_m * burst.range_m, 0.0) / (n - 1)) : 0.0;
  return burst;
}

RangeResult SimWorld::ResultFor(const BssidRef& ref, const BurstOutcome& burst, RangingMode mode,
                                int bw_mhz, Rng& rng) const {
  const ApRadio& radio = RadioOf(ref);
  RangeResult result;
  result.bssid = Bssid(ref);
  result.mode = mode;
  result.freq_mhz = radio.freq_mhz;
  result.bw_mhz = bw_mhz;
  result.attempts = burst.attempts;
  result.successes = burst.successes;
  if (burst.successes == 0) {
    result.status = RangeStatus::kNoResponse;
    return result;
  }
  result.status = RangeStatus::kSuccess;
  result.dist_m = OffsetM(ref.ap, ref.radio, mode) + burst.range_m + rng.Normal(0.0, kBssidJitterM);
  result.dist_sd_m = burst.sd_m;
  result.rssi_dbm = burst.rssi_dbm + rng.Normal(0.0, kBssidJitterDb);
  return result;
}

std::vector<ScanBss> SimWorld::Scan(const Eigen::Vector2d& xy, bool ftm_responders,
                                    Rng& rng) const {
  std::vector<ScanBss> heard;
  for (size_t ap = 0; ap < scenario_.aps.size(); ++ap) {
    const SiteAp& site_ap = scenario_.site.aps[ap];
    for (size_t r = 0; r < scenario_.aps[ap].radios.size(); ++r) {
      const ApRadio& radio = scenario_.aps[ap].radios[r];
      const LinkState link = Link(static_cast<int>(ap), static_cast<int>(r), xy);
      const double level_dbm =
          link.rssi_dbm + rng.Normal(0.0, scenario_.propagation.scan_fading_sd_db);
      const std::vector<std::string>& ssids =
          radio.family == BandFamily::k2g4 ? scenario_.ssids_2g4 : scenario_.ssids_5g;
      for (size_t slot = 0; slot < radio.bssids.size(); ++slot) {
        const double bss_dbm = level_dbm + rng.Normal(0.0, kScanBssJitterDb);
        if (!rng.Bernoulli(ScanDetectProbability(bss_dbm))) continue;
        ScanBss bss;
        bss.bssid = site_ap.bssids[radio.bssids[slot]];
        bss.freq_mhz = radio.freq_mhz;
        bss.signal_dbm = bss_dbm;
        bss.ssid = slot < ssids.size() ? ssids[slot] : "";
        bss.ftm_responder = ftm_responders;
        bss.bw_mhz = radio.bw_mhz;
        heard.push_back(std::move(bss));
      }
    }
  }
  return heard;
}

std::optional<BssidRef> SimWorld::FindBssid(const MacAddress& bssid) const {
  auto it = bssids_.find(bssid);
  if (it == bssids_.end()) return std::nullopt;
  return it->second;
}

const MacAddress& SimWorld::Bssid(const BssidRef& ref) const {
  return scenario_.site.aps[ref.ap].bssids[RadioOf(ref).bssids[ref.slot]];
}

const ApRadio& SimWorld::RadioOf(const BssidRef& ref) const {
  return scenario_.aps[ref.ap].radios[ref.radio];
}

double SimWorld::OffsetM(int ap, int radio, RangingMode mode) const {
  const ApRadio& ap_radio = scenario_.aps[ap].radios[radio];
  const auto sub_band = SubBandFromFrequency(ap_radio.freq_mhz);
  if (sub_band) {
    if (auto offset = offsets_.Find({scenario_.aps[ap].oui, *sub_band, mode})) return *offset;
  }
  return mode == RangingMode::kOneSided ? kSifsOffsetM : 0.0;
}

}  // namespace rttloc::core
