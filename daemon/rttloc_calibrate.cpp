// rttloc calibrate: offsets (and, with --model, the two-sided observation model) from replays with
// truth lines, by maximum likelihood (core/calibration.h).
#include <algorithm>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/crossing_loss.h"
#include "core/evaluation.h"
#include "core/file_io.h"
#include "core/replay.h"
#include "core/replay_session.h"
#include "core/site.h"
#include "daemon/config.h"
#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {
namespace {

struct CalibrateArgs {
  std::vector<std::string> replays;
  std::string site;
  std::string config;
  std::string out;
  bool model = false;
  std::string estimator = "model";
  bool json = false;
  double points_tolerance_m = 0.0;  // 0: no points-needed report
  bool self = false;                // the filter's own fixes instead of the truth lines
  bool walk = false;                // also choose [Motion] AdaptiveSpeed on the replays
  bool rssi = false;                // also fit the RSSI path loss with walls and obstacles
  std::string rssi_out;             // --rssi: also write its rttlocd.conf lines here
  int iterations = 1;               // --self: expectation-maximisation rounds
};

int Fail(const std::string& message) {
  std::fprintf(stderr, "rttloc calibrate: %s\n", message.c_str());
  return 1;
}

std::optional<double> SiteOffset(const core::Site& site, const core::OffsetKey& key) {
  for (const core::OffsetEntry& entry : site.offsets) {
    if (entry.key == key) return entry.offset_m;
  }
  return std::nullopt;
}

// Puts a fitted offset into the site, replacing the site's own for that key.
void SetOffset(core::Site& site, const core::OffsetFit& fit) {
  auto it = std::find_if(site.offsets.begin(), site.offsets.end(),
                         [&](const core::OffsetEntry& e) { return e.key == fit.key; });
  if (it != site.offsets.end()) {
    it->offset_m = fit.offset_m;
  } else {
    site.offsets.push_back({fit.key, fit.offset_m});
  }
}

nlohmann::json KeyJson(const core::OffsetKey& key, const std::string& site) {
  return {{"site", site},
          {"oui", key.oui.ToString()},
          {"band", std::string(core::SubBandName(key.band))},
          {"mode", std::string(core::RangingModeName(key.mode))}};
}

// With the site's own offset for the key, if it has one (a simulated site's are the truth).
nlohmann::json OffsetJson(const core::OffsetFit& fit, const core::Site& site) {
  nlohmann::json json = KeyJson(fit.key, site.name);
  json["offset_m"] = fit.offset_m;
  json["ci95_m"] = {fit.ci95_low_m, fit.ci95_high_m};
  json["n"] = fit.n;
  json["clusters"] = fit.clusters;
  if (auto given = SiteOffset(site, fit.key)) json["site_offset_m"] = *given;
  return json;
}

// Without ground truth (Horn 2020's bootstrapping; the E step of expectation-maximisation): runs
// the pipeline over the replay, offsets self-calibrating as in the daemon, and returns the replay
// with its truth lines replaced by the fixes confident enough for the self-calibration to learn
// from.
core::Result<core::Replay> WithOwnFixesAsTruth(const core::Site& site, core::Replay replay,
                                               const Config& config) {
  core::Replay input = replay;
  input.truth.clear();
  RTTLOC_ASSIGN_OR_RETURN(
      auto session,
      core::ReplaySession::Create(site, std::move(input), config.pipeline, config.locator));
  session->RunToEnd();
  replay.truth.clear();
  const double max_accuracy_m = config.pipeline.self_calibration.max_fix_accuracy_m;
  for (const core::ScoredFix& scored : session->fixes()) {
    if (scored.fix.accuracy_m > max_accuracy_m) continue;
    core::TruthEvent truth;
    truth.t_s = scored.fix.t_s;
    truth.position = Eigen::Vector3d(scored.fix.position_m.x(), scored.fix.position_m.y(), 0.0);
    truth.level = scored.fix.level;
    replay.truth.push_back(truth);
  }
  return replay;
}

// The filter over every replay with its truth, on the fitted sites: the error of each fix, as
// `rttloc evaluate` reports it.
core::Result<core::ErrorStats> ReplayErrors(
    const std::vector<core::Site>& sites, const std::vector<std::pair<int, core::Replay>>& replays,
    const Config& config) {
  std::vector<double> errors;
  for (const auto& [group, replay] : replays) {
    RTTLOC_ASSIGN_OR_RETURN(
        auto session,
        core::ReplaySession::Create(sites[group], replay, config.pipeline, config.locator));
    session->RunToEnd();
    const std::vector<double> more = session->Errors();
    errors.insert(errors.end(), more.begin(), more.end());
  }
  return core::ComputeErrorStats(std::move(errors));
}

// Which walk suits the site (docs/models.md section 4, "A site's own walk"): the adaptive one and
// the one at full speed, each scored by its median error over the replays; the lower wins.
core::Result<nlohmann::json> ChooseWalk(const std::vector<core::Site>& sites,
                                        const std::vector<std::pair<int, core::Replay>>& replays,
                                        const Config& config) {
  nlohmann::json candidates = nlohmann::json::array();
  bool best_adaptive = true;
  double best_median_m = 0.0;
  for (const bool adaptive : {true, false}) {
    Config candidate = config;
    candidate.pipeline.motion.adaptive_speed = adaptive;
    RTTLOC_ASSIGN_OR_RETURN(const core::ErrorStats error, ReplayErrors(sites, replays, candidate));
    if (error.count == 0) {
      return core::MakeError(core::ErrorCode::kInvalidArgument,
                             "--walk: the filter made no fix at a time with truth");
    }
    candidates.push_back({{"AdaptiveSpeed", adaptive ? "yes" : "no"},
                          {"fixes", error.count},
                          {"median_m", error.median},
                          {"p90_m", error.p90}});
    if (candidates.size() == 1 || error.median < best_median_m) {
      best_adaptive = adaptive;
      best_median_m = error.median;
    }
  }
  return nlohmann::json{{"AdaptiveSpeed", best_adaptive ? "yes" : "no"},
                        {"candidates", candidates}};
}

// The RSSI fit as rttlocd.conf lines, what they rest on in comments before them.
std::string RssiFitText(const nlohmann::json& rssi) {
  std::string text;
  const auto append = [&text](const char* format, auto... values) {
    const int size = std::snprintf(nullptr, 0, format, values...);
    if (size <= 0) return;
    std::string line(static_cast<size_t>(size) + 1, '\0');
    std::snprintf(line.data(), line.size(), format, values...);
    line.pop_back();
    text += line;
  };
  append(
      "# RSSI path loss with walls and obstacles, robust least squares over %zu scan levels of "
      "%zu radios (rttlocd.conf lines; ShadowingDb is the robust sd of what the fit leaves;\n"
      "# 95%% intervals of a bootstrap over %zu clusters, one AP near one place):\n",
      rssi["levels"].get<size_t>(), rssi["radios"].get<size_t>(), rssi["clusters"].get<size_t>());
  const auto interval = [](const nlohmann::json& ci95) {
    if (ci95.is_null()) return std::string("no interval (too few clusters)");
    char bounds[64];
    std::snprintf(bounds, sizeof(bounds), "95%% interval [%.2f, %.2f]", ci95[0].get<double>(),
                  ci95[1].get<double>());
    return std::string(bounds);
  };
  append("#   exponent: %s\n", interval(rssi["PathLossExponent_ci95"]).c_str());
  std::string obstacles;
  for (const auto& [kind, entry] : rssi["obstacles"].items()) {
    char item[96];
    std::snprintf(item, sizeof(item), "%s%s:%.2f", obstacles.empty() ? "" : ",", kind.c_str(),
                  entry["loss_db"].get<double>());
    obstacles += item;
    append("#   %s: %zu edges crossed, dB per edge %s\n", kind.c_str(),
           entry["edges_crossed"].get<size_t>(), interval(entry["ci95_db"]).c_str());
  }
  const size_t walls = rssi["walls_crossed"].get<size_t>();
  append("#   walls: %zu crossed%s%s\n", walls, walls > 0 ? ", dB per wall " : "",
         walls > 0 ? interval(rssi["WallLossDb_ci95"]).c_str() : "");
  append(
      "[Rssi]\nPathLossExponent=%.3g\nShadowingDb=%.2g\nWallLossDb=%.2f\n"
      "ObstacleLossDb=%s\nMaxCrossingLossDb=%.0f\n",
      rssi["PathLossExponent"].get<double>(), rssi["ShadowingDb"].get<double>(),
      rssi["WallLossDb"].get<double>(), obstacles.c_str(), rssi["MaxCrossingLossDb"].get<double>());
  return text;
}

int Run(const CalibrateArgs& args) {
  Config config;
  if (!args.config.empty()) {
    auto loaded = LoadConfig(args.config);
    if (!loaded) return Fail(loaded.error().ToString());
    config = *loaded;
  }
  if (args.iterations != 1 && !args.self) return Fail("--iterations needs --self");
  if (args.walk && args.self) return Fail("--walk needs truth lines: not with --self");
  // Each distinct site is its own group: offsets are fitted per site.
  std::vector<std::string> site_paths;
  std::vector<core::Site> sites;
  std::vector<std::pair<int, core::Replay>> replays;  // (group, replay)
  for (const std::string& path : args.replays) {
    auto replay = core::LoadReplay(path);
    if (!replay) return Fail(replay.error().ToString());
    const std::string site_path =
        !args.site.empty() ? args.site : core::ReplaySitePath(*replay, path).string();
    if (site_path.empty()) return Fail(path + ": names no site; give --site");
    if (!args.self && replay->truth.empty()) {
      return Fail(path + ": no truth lines to calibrate against (or use --self)");
    }
    auto found = std::find(site_paths.begin(), site_paths.end(), site_path);
    int group = static_cast<int>(found - site_paths.begin());
    if (found == site_paths.end()) {
      auto site = core::LoadSite(site_path);
      if (!site) return Fail(site.error().ToString());
      site_paths.push_back(site_path);
      sites.push_back(std::move(*site));
    }
    replays.emplace_back(group, std::move(*replay));
  }
  std::vector<std::string> devices;  // named by the replays' device lines, in order
  for (const auto& [group, replay] : replays) {
    for (const core::DeviceEvent& event : replay.devices) {
      if (std::find(devices.begin(), devices.end(), event.device) == devices.end()) {
        devices.push_back(event.device);
      }
    }
  }
  if (devices.size() > 1) {
    std::string names;
    for (const std::string& device : devices) names += (names.empty() ? "'" : ", '") + device + "'";
    std::fprintf(stderr,
                 "rttloc calibrate: warning: the replays come from %zu Wi-Fi devices (%s); "
                 "one-sided offsets depend on the device, so fit each device's replays apart\n",
                 devices.size(), names.c_str());
  }
  if (!args.rssi_out.empty() && !args.rssi) return Fail("--rssi-out needs --rssi");
  if (args.rssi && sites.size() != 1) {
    return Fail("--rssi needs the replays to share one site (they name " +
                std::to_string(sites.size()) + ")");
  }
  if (!args.out.empty() && sites.size() != 1) {
    return Fail("--out needs the replays to share one site (they name " +
                std::to_string(sites.size()) + ")");
  }

  // One pass with truth lines; with --self, each round runs the filter with the previous round's
  // offsets and model (the E step) and refits both against its confident fixes (the M step).
  std::vector<core::Site> fitted_sites = sites;
  std::vector<core::CalibrationSample> samples;
  std::vector<core::LevelSample> levels;  // scan levels at the truth (or the own fixes)
  std::vector<core::OffsetFit> offsets;
  core::TwoSidedModelParams two_sided = config.pipeline.two_sided;
  nlohmann::json out = nlohmann::json::object();
  for (int round = 0; round < args.iterations; ++round) {
    samples.clear();
    levels.clear();
    core::KnownPointIndex points;  // one place is one point in every replay
    Config round_config = config;
    round_config.pipeline.two_sided = two_sided;
    for (size_t i = 0; i < replays.size(); ++i) {
      const auto& [group, replay] = replays[i];
      const core::Replay* with_truth = &replay;
      core::Replay own_fixes;
      if (args.self) {
        auto own = WithOwnFixesAsTruth(fitted_sites[group], replay, round_config);
        if (!own) return Fail(args.replays[i] + ": " + own.error().ToString());
        own_fixes = std::move(*own);
        with_truth = &own_fixes;
      }
      auto more = core::CollectCalibrationSamples(
          sites[group], *with_truth, config.pipeline.grid.device_height_m, group, &points);
      samples.insert(samples.end(), more.begin(), more.end());
      if (args.rssi) {
        auto heard = core::CollectLevelSamples(sites[group], *with_truth,
                                               config.pipeline.grid.device_height_m);
        levels.insert(levels.end(), heard.begin(), heard.end());
      }
    }
    // Scan levels alone can be fitted (--rssi), but nothing else can.
    const bool levels_only = args.rssi && !args.model && !args.walk && args.out.empty() &&
                             args.points_tolerance_m <= 0.0;
    if (samples.empty() && !levels_only) return Fail("no successful ranges at times with truth");
    if (args.model) {
      auto fit = core::FitTwoSidedModel(samples, two_sided);
      if (!fit) return Fail(fit.error().ToString());
      two_sided = fit->params;
      out["two_sided_model"] = {{"TwoSidedRatioLeft", two_sided.ratio_left},
                                {"TwoSidedWidthLeft", two_sided.width_left},
                                {"TwoSidedRatioRight", two_sided.ratio_right},
                                {"TwoSidedWidthRight", two_sided.width_right},
                                {"TwoSidedSoftMeters", two_sided.soft_m},
                                {"TwoSidedOutlierWeight", two_sided.outliers.weight},
                                {"samples", fit->samples},
                                {"mean_log_likelihood", fit->mean_log_likelihood},
                                {"evaluations", fit->evaluations}};
    }
    const core::OneSidedModel one_sided_model(config.pipeline.one_sided);
    const core::TwoSidedRatioModel two_sided_model(two_sided);
    // Only the last round's intervals are reported.
    const int draws = round + 1 == args.iterations ? core::kOffsetBootstrapDraws : 0;
    offsets = args.estimator == "median"
                  ? core::MedianOffsets(samples)
                  : core::FitOffsets(samples, one_sided_model, two_sided_model, draws);
    for (const core::OffsetFit& fit : offsets) SetOffset(fitted_sites[fit.group], fit);
  }
  if (args.self) out["iterations"] = args.iterations;
  if (args.rssi) {
    if (levels.empty() && args.self) {
      return Fail("--rssi: no scan level of the site's APs at a confident fix (--self)");
    }
    auto fit = core::FitCrossingLosses(sites[0], levels);
    if (!fit) return Fail("--rssi: " + fit.error().ToString());
    const auto interval = [](const std::optional<core::LossInterval>& ci95) {
      return ci95 ? nlohmann::json::array({ci95->low, ci95->high}) : nlohmann::json();
    };
    nlohmann::json obstacles = nlohmann::json::object();
    for (const auto& [kind, db] : fit->losses.obstacle_edge_db) {
      auto ci95 = fit->obstacle_edge_db_ci95.find(kind);
      obstacles[kind] = {
          {"loss_db", db},
          {"ci95_db", interval(ci95 == fit->obstacle_edge_db_ci95.end()
                                   ? std::nullopt
                                   : std::optional<core::LossInterval>(ci95->second))},
          {"edges_crossed", fit->obstacle_edge_crossings[kind]}};
    }
    out["rssi"] = {{"PathLossExponent", fit->exponent},
                   {"PathLossExponent_ci95", interval(fit->exponent_ci95)},
                   {"WallLossDb", fit->losses.wall_db},
                   {"WallLossDb_ci95", interval(fit->wall_db_ci95)},
                   {"walls_crossed", fit->wall_crossings},
                   {"obstacles", obstacles},
                   {"MaxCrossingLossDb", fit->losses.max_db},
                   {"ShadowingDb", fit->residual_sd_db},
                   {"levels", fit->levels},
                   {"radios", fit->radios},
                   {"clusters", fit->clusters}};
    if (!args.rssi_out.empty()) {
      if (auto saved = core::WriteFileText(args.rssi_out, RssiFitText(out["rssi"])); !saved) {
        return Fail(saved.error().ToString());
      }
      std::fprintf(stderr, "rttloc calibrate: wrote the [Rssi] lines into %s\n",
                   args.rssi_out.c_str());
    }
  }
  if (samples.empty()) {  // --rssi alone: scan levels without ranges
    if (args.json) {
      std::printf("%s\n", out.dump(1).c_str());
    } else {
      std::fputs(RssiFitText(out["rssi"]).c_str(), stdout);
    }
    return 0;
  }
  if (args.walk) {
    Config fitted = config;
    fitted.pipeline.two_sided = two_sided;
    auto walk = ChooseWalk(fitted_sites, replays, fitted);
    if (!walk) return Fail(walk.error().ToString());
    out["walk"] = std::move(*walk);
  }
  const core::OneSidedModel one_sided_model(config.pipeline.one_sided);
  const core::TwoSidedRatioModel two_sided_model(two_sided);
  nlohmann::json offset_list = nlohmann::json::array();
  for (const core::OffsetFit& fit : offsets)
    offset_list.push_back(OffsetJson(fit, sites[fit.group]));
  out["offsets"] = offset_list;
  std::vector<core::PointsNeeded> needed;
  if (args.points_tolerance_m > 0.0) {
    needed =
        core::PointsToTolerance(samples, one_sided_model, two_sided_model, args.points_tolerance_m);
    nlohmann::json list = nlohmann::json::array();
    for (const core::PointsNeeded& entry : needed) {
      nlohmann::json json = KeyJson(entry.key, sites[entry.group].name);
      json["points"] = entry.points;
      json["median_needed"] = entry.median_needed;
      json["worst_needed"] = entry.worst_needed;
      list.push_back(json);
    }
    out["points_needed"] = {{"tolerance_m", args.points_tolerance_m}, {"keys", list}};
  }

  if (args.json) {
    std::printf("%s\n", out.dump(1).c_str());
  } else {
    if (args.model) {
      std::printf("# two-sided model, maximum likelihood over %zu ranges (rttlocd.conf lines):\n",
                  out["two_sided_model"]["samples"].get<size_t>());
      std::printf("[Model]\n");
      for (const char* key :
           {"TwoSidedRatioLeft", "TwoSidedWidthLeft", "TwoSidedRatioRight", "TwoSidedWidthRight",
            "TwoSidedSoftMeters", "TwoSidedOutlierWeight"}) {
        std::printf("%s=%.4g\n", key, out["two_sided_model"][key].get<double>());
      }
    }
    if (args.rssi) std::fputs(RssiFitText(out["rssi"]).c_str(), stdout);
    if (args.walk) {
      std::printf("# walk, by the median error over the replays with these offsets:\n");
      for (const nlohmann::json& candidate : out["walk"]["candidates"]) {
        std::printf("#   AdaptiveSpeed=%s: %.2f m median, %.2f m p90 over %zu fixes\n",
                    candidate["AdaptiveSpeed"].get<std::string>().c_str(),
                    candidate["median_m"].get<double>(), candidate["p90_m"].get<double>(),
                    candidate["fixes"].get<size_t>());
      }
      std::printf("[Motion]\nAdaptiveSpeed=%s\n",
                  out["walk"]["AdaptiveSpeed"].get<std::string>().c_str());
    }
    std::printf("%-20s %-9s %-8s %-10s %10s %21s %8s %10s\n", "site", "oui", "band", "mode",
                "offset_m", "95% interval", "ranges", "site's");
    for (const core::OffsetFit& fit : offsets) {
      const auto given = SiteOffset(sites[fit.group], fit.key);
      std::printf(
          "%-20s %-9s %-8s %-10s %10.3f [%9.3f, %9.3f] %8zu %10s\n", sites[fit.group].name.c_str(),
          fit.key.oui.ToString().c_str(), std::string(core::SubBandName(fit.key.band)).c_str(),
          std::string(core::RangingModeName(fit.key.mode)).c_str(), fit.offset_m, fit.ci95_low_m,
          fit.ci95_high_m, fit.n, given ? std::to_string(*given).substr(0, 10).c_str() : "-");
    }
    if (!needed.empty()) {
      std::printf(
          "\n# known points needed to stay within +-%.2f m of the all-points offset "
          "(20 random orders)\n",
          args.points_tolerance_m);
      std::printf("%-20s %-9s %-8s %-10s %7s %7s %7s\n", "site", "oui", "band", "mode", "points",
                  "median", "worst");
      for (const core::PointsNeeded& entry : needed) {
        auto count = [](size_t n) { return n == 0 ? std::string("never") : std::to_string(n); };
        std::printf("%-20s %-9s %-8s %-10s %7zu %7s %7s\n", sites[entry.group].name.c_str(),
                    entry.key.oui.ToString().c_str(),
                    std::string(core::SubBandName(entry.key.band)).c_str(),
                    std::string(core::RangingModeName(entry.key.mode)).c_str(), entry.points,
                    count(entry.median_needed).c_str(), count(entry.worst_needed).c_str());
      }
    }
  }
  if (!args.out.empty()) {
    core::Site site = sites[0];
    for (const core::OffsetFit& fit : offsets) SetOffset(site, fit);
    if (auto saved = core::SaveSite(site, args.out); !saved) return Fail(saved.error().ToString());
    std::fprintf(stderr, "rttloc calibrate: wrote %zu offsets into %s\n", site.offsets.size(),
                 args.out.c_str());
  }
  return 0;
}

}  // namespace

void RegisterCalibrate(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* command = app.add_subcommand(
      "calibrate", "fit offsets (and the two-sided model) from replays with truth lines");
  command->add_option("--replay", args->replays, "replay files with truth lines")
      ->required()
      ->expected(1, -1);
  command->add_option("--site", args->site,
                      "site file (default: the one each replay's header names)");
  command->add_option("--config", args->config, "rttlocd.conf with the starting model");
  command->add_flag("--model", args->model, "also fit the two-sided observation model");
  command
      ->add_option("--estimator", args->estimator,
                   "model: maximum likelihood under the observation model (for the grid); "
                   "median: median of range - distance (what least squares wants)")
      ->check(CLI::IsMember({"model", "median"}));
  command->add_flag("--self", args->self,
                    "no ground truth: run the filter (self-calibrating its offsets) and fit "
                    "against its own confident fixes instead of the truth lines");
  command
      ->add_option("--iterations", args->iterations,
                   "with --self: expectation-maximisation rounds, each running the filter with "
                   "the previous round's offsets and model")
      ->check(CLI::Range(1, 20));
  command->add_flag("--walk", args->walk,
                    "also choose the walk ([Motion] AdaptiveSpeed yes or no) that gives the lower "
                    "median error over the replays, with the fitted offsets and model");
  command->add_flag("--rssi", args->rssi,
                    "also fit the RSSI model's path-loss exponent and its losses per wall and "
                    "per obstacle edge crossed (by kind) from the scan levels, with 95% intervals");
  command->add_option("--rssi-out", args->rssi_out,
                      "with --rssi: also write its rttlocd.conf lines to this file (a drop-in, "
                      "such as /etc/rttloc/rttlocd.conf.d/50-rssi.conf)");
  command->add_option("--out", args->out, "write the site with the fitted offsets to this file");
  command->add_flag("--json", args->json, "print JSON instead of tables");
  command
      ->add_option("--points-needed", args->points_tolerance_m,
                   "also report how many known points each offset needed to stay within this "
                   "many metres of the fit from all of them")
      ->check(CLI::PositiveNumber);
  command->callback([args]() { CommandStatus() = Run(*args); });
}

}  // namespace rttloc::daemon
