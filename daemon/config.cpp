#include "daemon/config.h"

#include <ini.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <vector>

#include "core/file_io.h"
#include "core/sim/scenario.h"

namespace rttloc::daemon {
namespace {

using core::ErrorCode;
using core::MakeError;
using core::Result;

Result<double> ParseDouble(std::string_view text) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) {
    return MakeError(ErrorCode::kParse, "'" + std::string(text) + "' is not a number");
  }
  return value;
}

Result<long long> ParseInteger(std::string_view text) {
  long long value = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end) {
    return MakeError(ErrorCode::kParse, "'" + std::string(text) + "' is not an integer");
  }
  return value;
}

std::string FormatDouble(double value) {
  char buffer[64];
  auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, ec == std::errc() ? ptr : buffer);
}

// One configuration key: where it lives in Config, how to parse and print it.
struct Key {
  const char* section;
  const char* name;
  std::function<Result<void>(Config&, std::string_view)> parse;
  std::function<std::string(const Config&)> format;
};

Key DoubleKey(const char* section, const char* name, double min, double max,
              std::function<double&(Config&)> field) {
  return Key{
      section, name,
      [=](Config& config, std::string_view text) -> Result<void> {
        RTTLOC_ASSIGN_OR_RETURN(double value, ParseDouble(text));
        if (value < min || value > max) {
          return MakeError(ErrorCode::kInvalidArgument, "'" + std::string(text) + "' is outside " +
                                                            FormatDouble(min) + ".." +
                                                            FormatDouble(max));
        }
        field(config) = value;
        return core::Ok();
      },
      [=](const Config& config) { return FormatDouble(field(const_cast<Config&>(config))); }};
}

template <typename Int>
Key IntegerKey(const char* section, const char* name, long long min, long long max,
               std::function<Int&(Config&)> field) {
  return Key{
      section, name,
      [=](Config& config, std::string_view text) -> Result<void> {
        RTTLOC_ASSIGN_OR_RETURN(long long value, ParseInteger(text));
        if (value < min || value > max) {
          return MakeError(ErrorCode::kInvalidArgument, "'" + std::string(text) + "' is outside " +
                                                            std::to_string(min) + ".." +
                                                            std::to_string(max));
        }
        field(config) = static_cast<Int>(value);
        return core::Ok();
      },
      [=](const Config& config) { return std::to_string(field(const_cast<Config&>(config))); }};
}

// [Daemon] keys (rttlocd only; `rttloc evaluate` ignores them).
Key StringKey(const char* section, const char* name, std::function<std::string&(Config&)> field,
              std::function<Result<void>(std::string_view)> check = {}) {
  return Key{section, name,
             [=](Config& config, std::string_view text) -> Result<void> {
               if (check) RTTLOC_RETURN_IF_ERROR(check(text));
               field(config) = std::string(text);
               return core::Ok();
             },
             [=](const Config& config) { return field(const_cast<Config&>(config)); }};
}

Key YesNoKey(const char* section, const char* name, std::function<bool&(Config&)> field) {
  return Key{section, name,
             [=](Config& config, std::string_view text) -> Result<void> {
               if (text != "yes" && text != "no") {
                 return MakeError(ErrorCode::kInvalidArgument,
                                  "'" + std::string(text) + "' is not yes or no");
               }
               field(config) = text == "yes";
               return core::Ok();
             },
             [=](const Config& config) {
               return std::string(field(const_cast<Config&>(config)) ? "yes" : "no");
             }};
}

Result<void> CheckBackend(std::string_view text) {
  if (text == "nl80211" || text == "replay" || text == "sim") return core::Ok();
  return MakeError(ErrorCode::kInvalidArgument,
                   "'" + std::string(text) + "' is not nl80211, replay or sim");
}

Result<void> CheckScenario(std::string_view text) {
  std::string names;
  for (const std::string& name : core::ScenarioNames()) {
    if (text == name) return core::Ok();
    names += (names.empty() ? "" : ", ") + name;
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "'" + std::string(text) + "' is not a scenario (" + names + ")");
}

Result<void> CheckBus(std::string_view text) {
  if (text == "system" || text == "session" || text.find(':') != std::string_view::npos) {
    return core::Ok();
  }
  return MakeError(ErrorCode::kInvalidArgument,
                   "'" + std::string(text) + "' is not system, session or a D-Bus address");
}

void AddDaemonKeys(std::vector<Key>& k) {
  auto d = [](Config& c) -> DaemonOptions& { return c.daemon; };
  k.push_back(StringKey(
      "Daemon", "Backend", [d](Config& c) -> std::string& { return d(c).backend; }, CheckBackend));
  k.push_back(StringKey("Daemon", "Site", [d](Config& c) -> std::string& { return d(c).site; }));
  k.push_back(
      StringKey("Daemon", "Replay", [d](Config& c) -> std::string& { return d(c).replay; }));
  k.push_back(
      YesNoKey("Daemon", "ReplayLoop", [d](Config& c) -> bool& { return d(c).replay_loop; }));
  k.push_back(
      DoubleKey("Daemon", "Speed", 0.01, 1000.0, [d](Config& c) -> double& { return d(c).speed; }));
  k.push_back(StringKey(
      "Daemon", "SimScenario", [d](Config& c) -> std::string& { return d(c).sim_scenario; },
      CheckScenario));
  k.push_back(IntegerKey<int>("Daemon", "SimSeed", 0, 2'000'000'000,
                              [d](Config& c) -> int& { return d(c).sim_seed; }));
  k.push_back(IntegerKey<int>("Daemon", "SimWalk", 1, 1000,
                              [d](Config& c) -> int& { return d(c).sim_walk; }));
  k.push_back(YesNoKey("Daemon", "SimFtmResponders",
                       [d](Config& c) -> bool& { return d(c).sim_ftm_responders; }));
  k.push_back(
      StringKey("Daemon", "Interface", [d](Config& c) -> std::string& { return d(c).interface; }));
  k.push_back(StringKey(
      "Daemon", "Bus", [d](Config& c) -> std::string& { return d(c).bus; }, CheckBus));
  k.push_back(DoubleKey("Daemon", "FixTimeoutSec", 0.1, 3600.0,
                        [d](Config& c) -> double& { return d(c).fix_timeout_s; }));
  k.push_back(DoubleKey("Daemon", "ApForgetSec", 1.0, 86400.0,
                        [d](Config& c) -> double& { return d(c).ap_forget_s; }));
  k.push_back(
      IntegerKey<uint32_t>("Daemon", "MaxPosteriorCells", 1, 10'000'000,
                           [d](Config& c) -> uint32_t& { return d(c).max_posterior_cells; }));
  k.push_back(StringKey("Daemon", "NmeaSocket",
                        [d](Config& c) -> std::string& { return d(c).nmea_socket; }));
}

// [Calibration]: self-calibration of offsets while running (core/self_calibration.h) and where
// rttlocd keeps what it learned.
void AddCalibrationKeys(std::vector<Key>& k) {
  using core::SelfCalibrationOptions;
  auto s = [](Config& c) -> SelfCalibrationOptions& { return c.pipeline.self_calibration; };
  k.push_back(
      YesNoKey("Calibration", "SelfCalibration", [s](Config& c) -> bool& { return s(c).enabled; }));
  k.push_back(DoubleKey("Calibration", "OneSidedPriorMeters", 0.0, 3000.0,
                        [s](Config& c) -> double& { return s(c).one_sided_prior_m; }));
  k.push_back(IntegerKey<size_t>("Calibration", "InitSamples", 5, 100'000,
                                 [s](Config& c) -> size_t& { return s(c).init_samples; }));
  k.push_back(IntegerKey<size_t>("Calibration", "FloorInitMinAps", 1, 1000,
                                 [s](Config& c) -> size_t& { return s(c).floor_init_min_aps; }));
  k.push_back(IntegerKey<size_t>("Calibration", "FloorInitPatience", 1, 1000,
                                 [s](Config& c) -> size_t& { return s(c).floor_init_patience; }));
  k.push_back(IntegerKey<size_t>("Calibration", "JointStartEpochs", 0, 100'000,
                                 [s](Config& c) -> size_t& { return s(c).joint_epochs; }));
  k.push_back(DoubleKey("Calibration", "MismatchMeters", 1.0, 3000.0,
                        [s](Config& c) -> double& { return s(c).mismatch_m; }));
  k.push_back(DoubleKey("Calibration", "MaxFixAccuracyMeters", 0.1, 1000.0,
                        [s](Config& c) -> double& { return s(c).max_fix_accuracy_m; }));
  k.push_back(DoubleKey("Calibration", "MaxFixAgeSec", 0.01, 3600.0,
                        [s](Config& c) -> double& { return s(c).max_fix_age_s; }));
  k.push_back(IntegerKey<size_t>("Calibration", "RefitEverySamples", 5, 100'000,
                                 [s](Config& c) -> size_t& { return s(c).refit_every; }));
  k.push_back(IntegerKey<size_t>("Calibration", "WindowSamples", 5, 10'000'000,
                                 [s](Config& c) -> size_t& { return s(c).window; }));
  k.push_back(DoubleKey("Calibration", "MaxStepMeters", 0.01, 1000.0,
                        [s](Config& c) -> double& { return s(c).max_step_m; }));
  k.push_back(DoubleKey("Calibration", "FloorInitSdMeters", 0.0, 1000.0,
                        [s](Config& c) -> double& { return s(c).floor_init_sd_m; }));
  k.push_back(DoubleKey("Calibration", "FixInitSdMeters", 0.0, 1000.0,
                        [s](Config& c) -> double& { return s(c).fix_init_sd_m; }));
  k.push_back(DoubleKey("Calibration", "MinSdMeters", 0.0, 1000.0,
                        [s](Config& c) -> double& { return s(c).min_sd_m; }));
  k.push_back(YesNoKey("Calibration", "RefineSiteOffsets",
                       [s](Config& c) -> bool& { return s(c).refine_site_offsets; }));
  k.push_back(StringKey("Calibration", "StateFile",
                        [](Config& c) -> std::string& { return c.daemon.state_file; }));
  k.push_back(DoubleKey("Calibration", "SaveIntervalSec", 1.0, 86400.0,
                        [](Config& c) -> double& { return c.daemon.save_interval_s; }));
}

// "KIND:DB,KIND:DB": the loss of one crossed edge of an obstacle of each kind
// (core/crossing_loss.h).
Result<std::map<std::string, double>> ParseObstacleLosses(std::string_view text) {
  std::map<std::string, double> losses;
  for (size_t start = 0; start < text.size();) {
    size_t end = text.find(',', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view item = text.substr(start, end - start);
    start = end + 1;
    const size_t colon = item.find(':');
    if (colon == std::string_view::npos || colon == 0) {
      return MakeError(ErrorCode::kInvalidArgument, "'" + std::string(item) + "' is not KIND:DB");
    }
    RTTLOC_ASSIGN_OR_RETURN(const double db, ParseDouble(item.substr(colon + 1)));
    if (db < 0.0 || db > 60.0) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "'" + std::string(item) + "': the loss is outside 0..60");
    }
    if (!losses.emplace(std::string(item.substr(0, colon)), db).second) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "kind '" + std::string(item.substr(0, colon)) + "' is given twice");
    }
  }
  return losses;
}

// [Rssi]: scan levels as range evidence (core/rssi_model.h, core/rssi_calibration.h).
void AddRssiKeys(std::vector<Key>& k) {
  using core::RssiOptions;
  auto r = [](Config& c) -> RssiOptions& { return c.pipeline.rssi; };
  k.push_back(Key{"Rssi", "Use",
                  [r](Config& c, std::string_view text) -> Result<void> {
                    RTTLOC_ASSIGN_OR_RETURN(r(c).use, core::ParseRssiUse(text));
                    return core::Ok();
                  },
                  [r](const Config& c) {
                    return std::string(core::RssiUseName(r(const_cast<Config&>(c)).use));
                  }});
  k.push_back(DoubleKey("Rssi", "AloneEvidenceExponent", 0.01, 1.0,
                        [r](Config& c) -> double& { return r(c).alone_evidence_exponent; }));
  k.push_back(DoubleKey("Rssi", "MaxAgeSec", 0.01, 3600.0,
                        [r](Config& c) -> double& { return r(c).max_age_s; }));
  k.push_back(DoubleKey("Rssi", "AnsweredWithinSec", 0.0, 3600.0,
                        [r](Config& c) -> double& { return r(c).answered_within_s; }));
  k.push_back(DoubleKey("Rssi", "LevelAt1m2g4Dbm", -120.0, 40.0,
                        [r](Config& c) -> double& { return r(c).model.p0_2g4_dbm; }));
  k.push_back(DoubleKey("Rssi", "LevelAt1m5gDbm", -120.0, 40.0,
                        [r](Config& c) -> double& { return r(c).model.p0_5g_dbm; }));
  k.push_back(DoubleKey("Rssi", "LevelAt1m6gDbm", -120.0, 40.0,
                        [r](Config& c) -> double& { return r(c).model.p0_6g_dbm; }));
  k.push_back(DoubleKey("Rssi", "PathLossExponent", 1.0, 8.0,
                        [r](Config& c) -> double& { return r(c).model.exponent; }));
  k.push_back(DoubleKey("Rssi", "ShadowingDb", 0.5, 30.0,
                        [r](Config& c) -> double& { return r(c).model.shadow_sd_db; }));
  k.push_back(DoubleKey("Rssi", "OutlierWeight", 0.0, 0.99,
                        [r](Config& c) -> double& { return r(c).model.outlier_weight; }));
  k.push_back(DoubleKey("Rssi", "OutlierSpanDb", 1.0, 1000.0,
                        [r](Config& c) -> double& { return r(c).model.outlier_span_db; }));
  k.push_back(DoubleKey("Rssi", "WallLossDb", 0.0, 60.0,
                        [r](Config& c) -> double& { return r(c).crossing.wall_db; }));
  k.push_back(DoubleKey("Rssi", "MaxCrossingLossDb", 0.0, 60.0,
                        [r](Config& c) -> double& { return r(c).crossing.max_db; }));
  k.push_back(
      Key{"Rssi", "ObstacleLossDb",
          [r](Config& c, std::string_view text) -> Result<void> {
            RTTLOC_ASSIGN_OR_RETURN(r(c).crossing.obstacle_edge_db, ParseObstacleLosses(text));
            return core::Ok();
          },
          [r](const Config& c) {
            std::string text;
            for (const auto& [kind, db] : r(const_cast<Config&>(c)).crossing.obstacle_edge_db) {
              text += (text.empty() ? "" : ",") + kind + ":" + FormatDouble(db);
            }
            return text;
          }});
  k.push_back(
      YesNoKey("Rssi", "Learn", [r](Config& c) -> bool& { return r(c).calibration.enabled; }));
  k.push_back(DoubleKey("Rssi", "PriorSdDb", 0.0, 100.0,
                        [r](Config& c) -> double& { return r(c).calibration.prior_sd_db; }));
  k.push_back(IntegerKey<size_t>("Rssi", "InitLevels", 5, 100'000, [r](Config& c) -> size_t& {
    return r(c).calibration.init_samples;
  }));
  k.push_back(DoubleKey("Rssi", "LearnMaxFixAccuracyMeters", 0.1, 1000.0,
                        [r](Config& c) -> double& { return r(c).calibration.max_fix_accuracy_m; }));
  k.push_back(DoubleKey("Rssi", "LearnMaxFixAgeSec", 0.01, 3600.0,
                        [r](Config& c) -> double& { return r(c).calibration.max_fix_age_s; }));
  k.push_back(IntegerKey<size_t>("Rssi", "RefitEveryLevels", 5, 100'000, [r](Config& c) -> size_t& {
    return r(c).calibration.refit_every;
  }));
  k.push_back(IntegerKey<size_t>("Rssi", "WindowLevels", 5, 10'000'000,
                                 [r](Config& c) -> size_t& { return r(c).calibration.window; }));
  k.push_back(DoubleKey("Rssi", "MaxStepDb", 0.01, 100.0,
                        [r](Config& c) -> double& { return r(c).calibration.max_step_db; }));
  k.push_back(DoubleKey("Rssi", "ApPriorSdDb", 0.01, 100.0,
                        [r](Config& c) -> double& { return r(c).calibration.ap_prior_sd_db; }));
  k.push_back(DoubleKey("Rssi", "MinSdDb", 0.0, 100.0,
                        [r](Config& c) -> double& { return r(c).calibration.min_sd_db; }));
}

const std::vector<Key>& Keys() {
  static const std::vector<Key> keys = [] {
    using core::EstimatePoint;
    std::vector<Key> k;
    k.push_back(DoubleKey("Grid", "CellMeters", 0.05, 10.0,
                          [](Config& c) -> double& { return c.pipeline.grid.cell_m; }));
    k.push_back(DoubleKey("Grid", "DeviceHeightMeters", 0.0, 10.0,
                          [](Config& c) -> double& { return c.pipeline.grid.device_height_m; }));
    k.push_back(IntegerKey<size_t>("Grid", "MaxCells", 1, 100'000'000,
                                   [](Config& c) -> size_t& { return c.pipeline.grid.max_cells; }));
    k.push_back(DoubleKey("Ranging", "RateHz", 0.01, 100.0,
                          [](Config& c) -> double& { return c.locator.rate_hz; }));
    k.push_back(IntegerKey<int>("Ranging", "MaxTargets", 1, 64, [](Config& c) -> int& {
      return c.pipeline.selection.max_targets;
    }));
    k.push_back(IntegerKey<int>("Ranging", "BurstSize", 1, 31,
                                [](Config& c) -> int& { return c.pipeline.burst_size; }));
    k.push_back(Key{"Ranging", "Ftm",
                    [](Config& c, std::string_view text) -> Result<void> {
                      RTTLOC_ASSIGN_OR_RETURN(c.pipeline.ftm, core::ParseFtmUse(text));
                      return core::Ok();
                    },
                    [](const Config& c) { return std::string(core::FtmUseName(c.pipeline.ftm)); }});
    k.push_back(DoubleKey("Scan", "IntervalSec", 0.5, 3600.0,
                          [](Config& c) -> double& { return c.locator.scan_interval_s; }));
    k.push_back(Key{"Selection", "Strategy",
                    [](Config& c, std::string_view text) -> Result<void> {
                      RTTLOC_ASSIGN_OR_RETURN(c.pipeline.selection.strategy,
                                              core::ParseSelectionStrategy(text));
                      return core::Ok();
                    },
                    [](const Config& c) {
                      return std::string(
                          core::SelectionStrategyName(c.pipeline.selection.strategy));
                    }});
    k.push_back(DoubleKey("Selection", "KeepAliveSec", 0.0, 3600.0,
                          [](Config& c) -> double& { return c.pipeline.selection.keep_alive_s; }));
    k.push_back(DoubleKey("Motion", "SpeedMetersPerSec", 0.0, 50.0,
                          [](Config& c) -> double& { return c.pipeline.motion.speed_mps; }));
    k.push_back(DoubleKey("Motion", "HeadingPersistenceSec", 0.0, 60.0, [](Config& c) -> double& {
      return c.pipeline.motion.heading_persistence_s;
    }));
    k.push_back(Key{"Motion", "AdaptiveSpeed",
                    [](Config& c, std::string_view text) -> Result<void> {
                      if (text != "yes" && text != "no") {
                        return MakeError(ErrorCode::kInvalidArgument,
                                         "'" + std::string(text) + "' is not yes or no");
                      }
                      c.pipeline.motion.adaptive_speed = text == "yes";
                      return core::Ok();
                    },
                    [](const Config& c) {
                      return std::string(c.pipeline.motion.adaptive_speed ? "yes" : "no");
                    }});
    k.push_back(DoubleKey("Motion", "MinSpeedMetersPerSec", 0.0, 50.0,
                          [](Config& c) -> double& { return c.pipeline.motion.min_speed_mps; }));
    k.push_back(DoubleKey("Motion", "SpeedWindowSec", 0.1, 600.0,
                          [](Config& c) -> double& { return c.pipeline.motion.speed_window_s; }));
    k.push_back(DoubleKey("Motion", "AdaptiveMargin", 1.0, 10.0,
                          [](Config& c) -> double& { return c.pipeline.motion.adaptive_margin; }));
    k.push_back(DoubleKey("Motion", "LevelChangePerSec", 0.0, 1.0, [](Config& c) -> double& {
      return c.pipeline.motion.level_change_per_s;
    }));
    k.push_back(DoubleKey("Motion", "RelocalizePerSec", 0.0, 1.0,
                          [](Config& c) -> double& { return c.pipeline.motion.relocalize_per_s; }));
    k.push_back(DoubleKey("Model", "RateStepMeters", 0.01, 1.0,
                          [](Config& c) -> double& { return c.pipeline.rate_step_m; }));
    k.push_back(DoubleKey("Model", "EvidenceExponent", 0.01, 1.0,
                          [](Config& c) -> double& { return c.pipeline.evidence_exponent; }));
    k.push_back(DoubleKey("Model", "TwoSidedEvidenceExponent", 0.01, 1.0, [](Config& c) -> double& {
      return c.pipeline.two_sided_evidence_exponent;
    }));
    k.push_back(DoubleKey("Model", "StillEvidenceExponent", 0.01, 1.0,
                          [](Config& c) -> double& { return c.pipeline.still_evidence_exponent; }));
    k.push_back(DoubleKey(
        "Model", "TwoSidedStillEvidenceExponent", 0.001, 1.0,
        [](Config& c) -> double& { return c.pipeline.two_sided_still_evidence_exponent; }));
    k.push_back(DoubleKey("Model", "OneSidedOutlierWeight", 0.0, 0.99, [](Config& c) -> double& {
      return c.pipeline.one_sided.outliers.weight;
    }));
    k.push_back(DoubleKey("Model", "OutlierSpanMeters", 1.0, 10000.0, [](Config& c) -> double& {
      return c.pipeline.one_sided.outliers.span_m;
    }));
    k.push_back(DoubleKey("Model", "OneSidedX0Meters", 0.0, 100.0,
                          [](Config& c) -> double& { return c.pipeline.one_sided.x0_m; }));
    k.push_back(DoubleKey("Model", "OneSidedAlphaPerMeter", 1e-4, 10.0,
                          [](Config& c) -> double& { return c.pipeline.one_sided.alpha_per_m; }));
    k.push_back(DoubleKey("Model", "OneSidedAmplitude", 0.0, 100.0,
                          [](Config& c) -> double& { return c.pipeline.one_sided.amplitude; }));
    k.push_back(DoubleKey("Model", "OneSidedSigma0Meters", 0.01, 100.0,
                          [](Config& c) -> double& { return c.pipeline.one_sided.sigma0_m; }));
    k.push_back(DoubleKey("Model", "OneSidedSigmaSlope", 0.0, 10.0,
                          [](Config& c) -> double& { return c.pipeline.one_sided.sigma_slope; }));
    k.push_back(DoubleKey("Model", "OneSidedBetaPerMeter", 0.0, 10.0,
                          [](Config& c) -> double& { return c.pipeline.one_sided.beta_per_m; }));
    k.push_back(DoubleKey("Model", "TwoSidedRatioLeft", 0.1, 10.0,
                          [](Config& c) -> double& { return c.pipeline.two_sided.ratio_left; }));
    k.push_back(DoubleKey("Model", "TwoSidedWidthLeft", 1e-4, 10.0,
                          [](Config& c) -> double& { return c.pipeline.two_sided.width_left; }));
    k.push_back(DoubleKey("Model", "TwoSidedRatioRight", 0.1, 10.0,
                          [](Config& c) -> double& { return c.pipeline.two_sided.ratio_right; }));
    k.push_back(DoubleKey("Model", "TwoSidedWidthRight", 1e-4, 10.0,
                          [](Config& c) -> double& { return c.pipeline.two_sided.width_right; }));
    k.push_back(DoubleKey("Model", "TwoSidedSoftMeters", 0.0, 100.0,
                          [](Config& c) -> double& { return c.pipeline.two_sided.soft_m; }));
    k.push_back(DoubleKey("Model", "TwoSidedOutlierWeight", 0.0, 0.99, [](Config& c) -> double& {
      return c.pipeline.two_sided.outliers.weight;
    }));
    k.push_back(Key{"Estimate", "Point",
                    [](Config& c, std::string_view text) -> Result<void> {
                      if (text == "mean") {
                        c.pipeline.point = EstimatePoint::kMean;
                      } else if (text == "mode") {
                        c.pipeline.point = EstimatePoint::kMode;
                      } else {
                        return MakeError(ErrorCode::kInvalidArgument,
                                         "'" + std::string(text) + "' is not mean or mode");
                      }
                      return core::Ok();
                    },
                    [](const Config& c) {
                      return std::string(c.pipeline.point == EstimatePoint::kMean ? "mean"
                                                                                  : "mode");
                    }});
    AddRssiKeys(k);
    AddCalibrationKeys(k);
    AddDaemonKeys(k);
    return k;
  }();
  return keys;
}

// Both models spread their outliers over the same span: one key sets both.
void ShareOutlierSpan(Config& config) {
  config.pipeline.two_sided.outliers.span_m = config.pipeline.one_sided.outliers.span_m;
}

struct ParseState {
  Config config;
  std::set<std::pair<std::string, std::string>> seen;
  std::optional<core::Error> error;  // the first one
};

int Handle(void* user, const char* section, const char* name, const char* value) {
  auto* state = static_cast<ParseState*>(user);
  if (state->error) return 0;
  auto fail = [&](const std::string& message) {
    state->error = MakeError(ErrorCode::kInvalidArgument, message);
    return 0;
  };
  const std::string where = std::string("[") + section + "] " + name;
  for (const Key& key : Keys()) {
    if (key.section != std::string_view(section) || key.name != std::string_view(name)) continue;
    if (!state->seen.emplace(section, name).second) return fail(where + ": set twice");
    auto parsed = key.parse(state->config, value);
    if (!parsed) return fail(where + ": " + parsed.error().message);
    return 1;
  }
  for (const Key& key : Keys()) {
    if (key.section == std::string_view(section)) return fail(where + ": unknown key");
  }
  return fail(where + ": unknown section [" + section + "]");
}

// Parses one file's text into `state`, whose configuration may come from files before it.
Result<void> ParseInto(ParseState& state, std::string_view text, const std::string& source) {
  state.seen.clear();  // a key set twice is an error within one file, not across its drop-ins
  const std::string copy(text);  // inih needs a terminated string
  const int line = ini_parse_string(copy.c_str(), Handle, &state);
  if (line != 0 || state.error) {
    const std::string message =
        state.error ? state.error->message : "malformed line (want Key=Value or [Section])";
    return MakeError(ErrorCode::kParse, source + ":" + std::to_string(line) + ": " + message);
  }
  return core::Ok();
}

Result<Config> Finish(ParseState& state, const std::string& source) {
  ShareOutlierSpan(state.config);
  auto valid = state.config.pipeline.Validate();
  if (!valid) return MakeError(ErrorCode::kInvalidArgument, source + ": " + valid.error().message);
  auto locator_valid = state.config.locator.Validate();
  if (!locator_valid) {
    return MakeError(ErrorCode::kInvalidArgument, source + ": " + locator_valid.error().message);
  }
  return state.config;
}

}  // namespace

Result<Config> ParseConfig(std::string_view text, const std::string& source) {
  ParseState state;
  RTTLOC_RETURN_IF_ERROR(ParseInto(state, text, source));
  return Finish(state, source);
}

std::vector<std::filesystem::path> ConfigDropIns(const std::filesystem::path& path) {
  std::vector<std::filesystem::path> drop_ins;
  std::error_code ec;
  std::filesystem::path folder = path;
  folder += ".d";
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end;
       it.increment(ec)) {
    if (it->path().extension() == ".conf" && it->is_regular_file(ec)) {
      drop_ins.push_back(it->path());
    }
  }
  std::sort(drop_ins.begin(), drop_ins.end());
  return drop_ins;
}

Result<Config> LoadConfig(const std::filesystem::path& path) {
  ParseState state;
  RTTLOC_ASSIGN_OR_RETURN(std::string text, core::ReadFileText(path));
  RTTLOC_RETURN_IF_ERROR(ParseInto(state, text, path.string()));
  std::string sources = path.string();
  for (const std::filesystem::path& drop_in : ConfigDropIns(path)) {
    RTTLOC_ASSIGN_OR_RETURN(std::string more, core::ReadFileText(drop_in));
    RTTLOC_RETURN_IF_ERROR(ParseInto(state, more, drop_in.string()));
    sources += ", " + drop_in.string();
  }
  return Finish(state, sources);
}

std::string FormatConfig(const Config& config) {
  std::string text;
  for (const Key& key : Keys()) {
    text += std::string("[") + key.section + "] " + key.name + "=" + key.format(config) + "\n";
  }
  return text;
}

}  // namespace rttloc::daemon
