#include "core/crossing_loss.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "core/calibration.h"
#include "core/evaluation.h"
#include "core/split_mix64.h"

namespace rttloc::core {
namespace {

constexpr double kCodeDb = 0.25;  // CellScale code resolution

double FactorOf(double loss_db, double exponent) {
  return std::pow(10.0, loss_db / (10.0 * exponent));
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

namespace {

// The regression behind FitCrossingLosses: one row per level, columns a level at 1 m per radio,
// then n, then one loss per kind crossed.
struct LossDesign {
  struct Row {
    int radio = 0;
    double log_distance = 0.0;   // -10 log10(max(d, 1 m))
    std::vector<double> counts;  // crossings per kind; may be shorter than kinds
    double level_dbm = 0.0;
    size_t cluster = 0;
  };
  int radio_count = 0;
  std::vector<std::string> kinds;  // "" is the walls
  std::vector<Row> rows;

  int columns() const { return radio_count + 1 + static_cast<int>(kinds.size()); }
};

struct LossSolution {
  Eigen::VectorXd theta;
  double scale_db = 0.0;
  std::vector<bool> crossed;  // per kind: some row counted crosses it
};

// Iteratively reweighted (Huber) least squares, each row counted `multiplicity` times. A loss that
// goes negative is held at 0 from then on; a column no counted row touches is held at 0.
LossSolution SolveLosses(const LossDesign& design, const std::vector<int>& multiplicity) {
  const int columns = design.columns();
  const int first_loss = design.radio_count + 1;
  const size_t kinds = design.kinds.size();
  LossSolution solution;
  solution.theta = Eigen::VectorXd::Zero(columns);
  solution.crossed.assign(kinds, false);
  std::vector<bool> free(kinds, true);
  std::vector<double> weights(design.rows.size(), 1.0);
  std::vector<double> magnitudes(design.rows.size());
  std::vector<double> counted;  // magnitudes, each as often as its row is counted
  std::vector<int> index;       // a row's non-zero columns
  std::vector<double> value;
  for (int iteration = 0; iteration < 30; ++iteration) {
    Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(columns, columns);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(columns);
    for (size_t i = 0; i < design.rows.size(); ++i) {
      if (multiplicity[i] == 0) continue;
      const LossDesign::Row& row = design.rows[i];
      index.assign({row.radio, design.radio_count});
      value.assign({1.0, row.log_distance});
      for (size_t k = 0; k < row.counts.size(); ++k) {
        if (row.counts[k] == 0.0 || !free[k]) continue;
        index.push_back(first_loss + static_cast<int>(k));
        value.push_back(-row.counts[k]);
        solution.crossed[k] = true;
      }
      const double weight = weights[i] * multiplicity[i];
      for (size_t a = 0; a < index.size(); ++a) {
        rhs(index[a]) += weight * row.level_dbm * value[a];
        for (size_t b = 0; b < index.size(); ++b) {
          normal(index[a], index[b]) += weight * value[a] * value[b];
        }
      }
    }
    for (int c = 0; c < columns; ++c) {
      if (normal(c, c) == 0.0) normal(c, c) = 1.0;  // theta_c = 0
    }
    solution.theta = normal.ldlt().solve(rhs);
    for (size_t k = 0; k < kinds; ++k) {
      double& loss_db = solution.theta(first_loss + static_cast<int>(k));
      if (loss_db < 0.0) free[k] = false;
      if (!free[k]) loss_db = 0.0;
    }
    counted.clear();
    for (size_t i = 0; i < design.rows.size(); ++i) {
      const LossDesign::Row& row = design.rows[i];
      double crossed_db = 0.0;
      for (size_t k = 0; k < row.counts.size(); ++k) {
        crossed_db += row.counts[k] * solution.theta(first_loss + static_cast<int>(k));
      }
      magnitudes[i] = std::fabs(row.level_dbm - solution.theta(row.radio) -
                                solution.theta(design.radio_count) * row.log_distance + crossed_db);
      counted.insert(counted.end(), static_cast<size_t>(multiplicity[i]), magnitudes[i]);
    }
    solution.scale_db = std::max(1.4826 * Median(counted), 1e-3);
    const double huber_db = 1.345 * solution.scale_db;
    for (size_t i = 0; i < design.rows.size(); ++i) {
      weights[i] = magnitudes[i] <= huber_db ? 1.0 : huber_db / magnitudes[i];
    }
  }
  return solution;
}

LossInterval PercentileInterval(std::vector<double> draws) {
  std::sort(draws.begin(), draws.end());
  return {PercentileOfSorted(draws, 0.025), PercentileOfSorted(draws, 0.975)};
}

}  // namespace

Result<CrossingLossFit> FitCrossingLosses(const Site& site, std::span<const LevelSample> samples,
                                          int bootstrap_draws, uint64_t seed) {
  if (samples.empty()) {
    return MakeError(ErrorCode::kInvalidArgument, "no scan level of the site's APs with truth");
  }
  LossDesign design;
  std::map<std::pair<int, BandFamily>, int> radios;
  for (const LevelSample& s : samples) radios.try_emplace({s.ap_index, s.family}, radios.size());
  design.radio_count = static_cast<int>(radios.size());
  std::map<int, ObstacleIndex> indexes;
  for (const Floor& floor : site.floors) indexes.try_emplace(floor.level, site, floor.level);
  std::map<std::tuple<int, int64_t, int64_t, int>, size_t> clusters;
  CrossingLossFit fit;
  for (const LevelSample& s : samples) {
    LossDesign::Row& row = design.rows.emplace_back();
    row.radio = radios.at({s.ap_index, s.family});
    row.log_distance = -10.0 * std::log10(std::max(s.distance_m, 1.0));
    row.level_dbm = s.level_dbm;
    const auto cell = [](double v_m) {
      return static_cast<int64_t>(std::floor(v_m / kLevelClusterCellM));
    };
    row.cluster =
        clusters.try_emplace({s.ap_index, cell(s.xy.x()), cell(s.xy.y()), s.level}, clusters.size())
            .first->second;
    const SiteAp& ap = site.aps[s.ap_index];
    auto index = indexes.find(s.level);
    if (ap.level != s.level || index == indexes.end()) continue;
    const Crossings crossings = index->second.Cross(ap.position.head<2>(), s.xy);
    auto add = [&](const std::string& kind, int n) {
      if (n == 0) return;
      auto it = std::find(design.kinds.begin(), design.kinds.end(), kind);
      const size_t k = static_cast<size_t>(it - design.kinds.begin());
      if (it == design.kinds.end()) design.kinds.push_back(kind);
      if (row.counts.size() <= k) row.counts.resize(k + 1, 0.0);
      row.counts[k] += n;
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
  const int columns = design.columns();
  if (samples.size() < static_cast<size_t>(columns) + 10) {
    return MakeError(ErrorCode::kInvalidArgument,
                     std::to_string(samples.size()) + " scan levels with truth cannot fit " +
                         std::to_string(columns) + " parameters (levels at 1 m, exponent, losses)");
  }
  if (std::none_of(samples.begin(), samples.end(),
                   [](const LevelSample& s) { return s.distance_m > 1.0; })) {
    return MakeError(ErrorCode::kInvalidArgument, "every scan level is within 1 m of its AP");
  }

  const LossSolution solution = SolveLosses(design, std::vector<int>(design.rows.size(), 1));
  if (!solution.theta.allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "the crossing-loss fit did not converge");
  }
  const int first_loss = design.radio_count + 1;
  fit.exponent = solution.theta(design.radio_count);
  fit.losses.max_db = kNoCapDb;
  const auto set_loss = [&](const std::string& kind, double db) {
    (kind.empty() ? fit.losses.wall_db : fit.losses.obstacle_edge_db[kind]) = db;
  };
  for (size_t k = 0; k < design.kinds.size(); ++k) {
    // What the config takes.
    set_loss(design.kinds[k], std::min(solution.theta(first_loss + static_cast<int>(k)), kNoCapDb));
  }
  fit.residual_sd_db = solution.scale_db;
  fit.levels = samples.size();
  fit.radios = radios.size();
  fit.clusters = clusters.size();
  if (bootstrap_draws <= 0 || clusters.size() < kLossBootstrapMinClusters) return fit;

  SplitMix64 random(seed);
  std::vector<int> cluster_draws(clusters.size());
  std::vector<int> multiplicity(design.rows.size());
  std::vector<double> exponents;
  std::vector<std::vector<double>> losses(design.kinds.size());
  for (int draw = 0; draw < bootstrap_draws; ++draw) {
    std::fill(cluster_draws.begin(), cluster_draws.end(), 0);
    for (size_t i = 0; i < clusters.size(); ++i) ++cluster_draws[random.Next() % clusters.size()];
    for (size_t i = 0; i < design.rows.size(); ++i) {
      multiplicity[i] = cluster_draws[design.rows[i].cluster];
    }
    const LossSolution resampled = SolveLosses(design, multiplicity);
    if (!resampled.theta.allFinite()) continue;
    exponents.push_back(resampled.theta(design.radio_count));
    for (size_t k = 0; k < design.kinds.size(); ++k) {
      if (resampled.crossed[k]) {
        losses[k].push_back(resampled.theta(first_loss + static_cast<int>(k)));
      }
    }
  }
  const size_t enough = static_cast<size_t>(bootstrap_draws) / 2;
  if (exponents.size() >= enough) fit.exponent_ci95 = PercentileInterval(exponents);
  for (size_t k = 0; k < design.kinds.size(); ++k) {
    if (losses[k].size() < enough) continue;
    const LossInterval interval = PercentileInterval(losses[k]);
    if (design.kinds[k].empty()) {
      fit.wall_db_ci95 = interval;
    } else {
      fit.obstacle_edge_db_ci95[design.kinds[k]] = interval;
    }
  }
  return fit;
}

}  // namespace rttloc::core
