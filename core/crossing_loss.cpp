#include "core/crossing_loss.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/calibration.h"
#include "core/evaluation.h"

namespace rttloc::core {
namespace {

constexpr double kCodeDb = 0.25;  // CellScale code resolution

double FactorOf(double loss_db, double exponent) {
  return std::pow(10.0, loss_db / (10.0 * exponent));
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  return values[mid];
}

}  // namespace

bool CrossingLossParams::Any() const {
  if (wall_db > 0.0) return true;
  for (const auto& [kind, db] : obstacle_edge_db) {
    if (db > 0.0) return true;
  }
  return false;
}

Result<void> CrossingLossParams::Validate() const {
  bool ok = wall_db >= 0.0 && wall_db <= kNoCapDb && max_db >= 0.0 && max_db <= kNoCapDb;
  for (const auto& [kind, db] : obstacle_edge_db) {
    ok &= !kind.empty() && db >= 0.0 && db <= kNoCapDb;
  }
  if (!ok) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "crossing losses and their cap must be in 0..60 dB, for named kinds");
  }
  return Ok();
}

CrossingLossMap::CrossingLossMap(const Site& site, const GridMap& map,
                                 const CrossingLossParams& params, double exponent)
    : site_(&site), map_(&map), params_(params), enabled_(params.Any()) {
  if (!enabled_) return;
  for (size_t code = 0; code < factors_.size(); ++code) {
    factors_[code] = static_cast<float>(FactorOf(static_cast<double>(code) * kCodeDb, exponent));
  }
  for (const Floor& floor : site.floors) indexes_.try_emplace(floor.level, site, floor.level);
}

double CrossingLossMap::Sum(const ObstacleIndex& index, const Eigen::Vector2d& from,
                            const Eigen::Vector2d& to) const {
  const Crossings crossings = index.Cross(from, to);
  double loss_db = crossings.wall_segments * params_.wall_db;
  for (size_t kind = 0; kind < crossings.obstacle_edges.size(); ++kind) {
    if (crossings.obstacle_edges[kind] == 0) continue;
    auto it = params_.obstacle_edge_db.find(index.kinds()[kind]);
    if (it != params_.obstacle_edge_db.end())
      loss_db += crossings.obstacle_edges[kind] * it->second;
  }
  return std::min(loss_db, params_.max_db);
}

double CrossingLossMap::LossDb(int ap_index, const Eigen::Vector2d& xy, int level_id) const {
  if (!enabled_) return 0.0;
  const SiteAp& ap = site_->aps[ap_index];
  auto index = indexes_.find(level_id);
  if (ap.level != level_id || index == indexes_.end()) return 0.0;
  return Sum(index->second, ap.position.head<2>(), xy);
}

const CellScale& CrossingLossMap::CellsOf(int ap_index) const {
  std::unique_ptr<CellScale>& cells = cells_[ap_index];
  if (cells) return *cells;
  cells = std::make_unique<CellScale>();
  cells->factors = factors_.data();
  const SiteAp& ap = site_->aps[ap_index];
  cells->level_index = map_->LevelIndex(ap.level);
  auto index = indexes_.find(ap.level);
  if (cells->level_index < 0 || index == indexes_.end()) {
    cells->level_index = -1;  // no cell of the grid is on the AP's level: nothing to scale
    return *cells;
  }
  cells->codes.assign(map_->cells_per_level(), 0);
  for (int iy = 0; iy < map_->ny(); ++iy) {
    for (int ix = 0; ix < map_->nx(); ++ix) {
      const size_t cell = map_->Index(cells->level_index, iy, ix);
      if (!map_->IsFree(cell)) continue;
      const double loss_db = Sum(index->second, ap.position.head<2>(),
                                 Eigen::Vector2d(map_->CellX(ix), map_->CellY(iy)));
      const uint8_t code =
          static_cast<uint8_t>(std::min<long>(std::lround(loss_db / kCodeDb), 255));
      cells->codes[cell - map_->Index(cells->level_index, 0, 0)] = code;
      cells->max_factor = std::max(cells->max_factor, static_cast<double>(factors_[code]));
    }
  }
  return *cells;
}

std::vector<LevelSample> CollectLevelSamples(const Site& site, const Replay& replay,
                                             double device_height_m) {
  const std::map<MacAddress, size_t> aps = ApIndexByBssid(site);
  const TruthTrack truth(replay.truth);
  std::vector<LevelSample> samples;
  for (const ScanEvent& scan : replay.scans) {
    const std::optional<TruthEvent> where = truth.TruthAt(scan.t_s);
    if (!where) continue;
    const Eigen::Vector3d device = DeviceAtTruth(site, *where, device_height_m);
    std::map<std::pair<int, BandFamily>, std::pair<double, int>> sums;  // level sum, count
    for (size_t i = 0; i < scan.bss.size(); ++i) {
      const ScanBss& bss = scan.bss[i];
      // A cached level was heard elsewhere, earlier.
      if (!scan.seen_s.empty() && scan.seen_s[i] < scan.t_s - 1.0) continue;
      auto ap = aps.find(bss.bssid);
      const std::optional<SubBand> band = SubBandFromFrequency(bss.freq_mhz);
      if (ap == aps.end() || !band) continue;
      auto& sum = sums[{static_cast<int>(ap->second), FamilyOf(*band)}];
      sum.first += bss.signal_dbm;
      ++sum.second;
    }
    for (const auto& [key, sum] : sums) {
      const SiteAp& ap = site.aps[key.first];
      const Eigen::Vector3d ap_m(ap.position.x(), ap.position.y(),
                                 site.AbsoluteZ(ap.level, ap.position.z()));
      samples.push_back({key.first, key.second, sum.first / sum.second, device.head<2>(),
                         where->level, (ap_m - device).norm()});
    }
  }
  return samples;
}

Result<CrossingLossFit> FitCrossingLosses(const Site& site, std::span<const LevelSample> samples) {
  // Columns: a level at 1 m per radio, then n, then one loss per wall or obstacle kind crossed.
  std::map<std::pair<int, BandFamily>, int> radios;
  for (const LevelSample& s : samples) radios.try_emplace({s.ap_index, s.family}, radios.size());
  std::map<int, ObstacleIndex> indexes;
  for (const Floor& floor : site.floors) indexes.try_emplace(floor.level, site, floor.level);
  std::vector<std::string> kinds;  // "" is the walls
  std::vector<std::vector<double>> counts(samples.size());
  CrossingLossFit fit;
  for (size_t i = 0; i < samples.size(); ++i) {
    const LevelSample& s = samples[i];
    const SiteAp& ap = site.aps[s.ap_index];
    auto index = indexes.find(s.level);
    if (ap.level != s.level || index == indexes.end()) continue;
    const Crossings crossings = index->second.Cross(ap.position.head<2>(), s.xy);
    auto add = [&](const std::string& kind, int n) {
      if (n == 0) return;
      auto it = std::find(kinds.begin(), kinds.end(), kind);
      const size_t k = static_cast<size_t>(it - kinds.begin());
      if (it == kinds.end()) kinds.push_back(kind);
      if (counts[i].size() <= k) counts[i].resize(k + 1, 0.0);
      counts[i][k] += n;
    };
    add("", crossings.wall_segments);
    fit.wall_crossings += crossings.wall_segments;
    for (size_t kind = 0; kind < crossings.obstacle_edges.size(); ++kind) {
      add(index->second.kinds()[kind], crossings.obstacle_edges[kind]);
      if (crossings.obstacle_edges[kind] > 0) {
        fit.obstacle_edge_crossings[index->second.kinds()[kind]] += crossings.obstacle_edges[kind];
      }
    }
  }
  const int radio_count = static_cast<int>(radios.size());
  const int columns = radio_count + 1 + static_cast<int>(kinds.size());
  if (samples.size() < static_cast<size_t>(columns) + 10) {
    return MakeError(ErrorCode::kInvalidArgument,
                     std::to_string(samples.size()) + " scan levels with truth cannot fit " +
                         std::to_string(columns) + " parameters (levels at 1 m, exponent, losses)");
  }
  if (std::none_of(samples.begin(), samples.end(),
                   [](const LevelSample& s) { return s.distance_m > 1.0; })) {
    return MakeError(ErrorCode::kInvalidArgument, "every scan level is within 1 m of its AP");
  }

  // Iteratively reweighted least squares, from no losses and n = 3.
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(columns);
  theta(radio_count) = 3.0;
  std::vector<bool> free(kinds.size(), true);  // a loss that went negative is held at 0
  std::vector<double> weights(samples.size(), 1.0);
  std::vector<double> magnitudes(samples.size());
  double scale_db = 0.0;
  for (int iteration = 0; iteration < 30; ++iteration) {
    Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(columns, columns);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(columns);
    Eigen::VectorXd row(columns);
    for (size_t i = 0; i < samples.size(); ++i) {
      const LevelSample& s = samples[i];
      row.setZero();
      row(radios.at({s.ap_index, s.family})) = 1.0;
      row(radio_count) = -10.0 * std::log10(std::max(s.distance_m, 1.0));
      for (size_t k = 0; k < counts[i].size(); ++k) {
        if (free[k]) row(radio_count + 1 + k) = -counts[i][k];
      }
      normal.noalias() += weights[i] * row * row.transpose();
      rhs.noalias() += weights[i] * s.level_dbm * row;
    }
    for (size_t k = 0; k < kinds.size(); ++k) {
      if (!free[k]) normal(radio_count + 1 + k, radio_count + 1 + k) = 1.0;  // theta_k = 0
    }
    theta = normal.ldlt().solve(rhs);
    for (size_t k = 0; k < kinds.size(); ++k) {
      if (theta(radio_count + 1 + k) < 0.0) free[k] = false;
      if (!free[k]) theta(radio_count + 1 + k) = 0.0;
    }
    for (size_t i = 0; i < samples.size(); ++i) {
      const LevelSample& s = samples[i];
      double crossed_db = 0.0;
      for (size_t k = 0; k < counts[i].size(); ++k) {
        crossed_db += counts[i][k] * theta(radio_count + 1 + k);
      }
      magnitudes[i] = std::fabs(
          s.level_dbm - theta(radios.at({s.ap_index, s.family})) +
          10.0 * theta(radio_count) * std::log10(std::max(s.distance_m, 1.0)) + crossed_db);
    }
    scale_db = std::max(1.4826 * Median(magnitudes), 1e-3);
    const double huber_db = 1.345 * scale_db;
    for (size_t i = 0; i < samples.size(); ++i) {
      weights[i] = magnitudes[i] <= huber_db ? 1.0 : huber_db / magnitudes[i];
    }
  }
  if (!theta.allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "the crossing-loss fit did not converge");
  }
  fit.exponent = theta(radio_count);
  fit.losses.max_db = kNoCapDb;
  for (size_t k = 0; k < kinds.size(); ++k) {
    const double db = std::min(theta(radio_count + 1 + k), kNoCapDb);  // what the config takes
    if (kinds[k].empty()) {
      fit.losses.wall_db = db;
    } else {
      fit.losses.obstacle_edge_db[kinds[k]] = db;
    }
  }
  fit.residual_sd_db = scale_db;
  fit.levels = samples.size();
  fit.radios = radios.size();
  return fit;
}

}  // namespace rttloc::core
