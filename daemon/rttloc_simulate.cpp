// rttloc simulate: writes a scenario's site file and dense replays of walks through it
// (docs/simulator.md, DESIGN.md sec. 4-5).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <system_error>

#include "core/file_io.h"
#include "core/replay.h"
#include "core/result.h"
#include "core/sim/dense_replay.h"
#include "core/sim/range_stats.h"
#include "core/sim/scenario.h"
#include "core/sim/sim_world.h"
#include "core/site.h"
#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {
namespace {

struct SimulateOptions {
  std::string scenario;
  std::string out_dir;
  double seconds = 300.0;
  uint64_t seed = 1;
  int walks = 1;
  bool no_offsets = false;
  std::string mode = "one_sided";
  int bw_mhz = 20;
  int burst_size = 2;
  double range_period_s = 0.25;
  bool stats = false;
  int survey_points = 0;  // 0: no known-point survey
  bool ap_to_ap = false;
  double dwell_s = 10.0;
};

void PrintStats(const core::Site& truth_site, const std::string& text, const std::string& name,
                core::RangingMode mode) {
  auto replay = core::ParseReplay(text, name);
  if (!replay) {
    std::fprintf(stderr, "rttloc simulate: %s\n", replay.error().ToString().c_str());
    return;
  }
  const auto samples = core::RangeSamplesFromReplay(truth_site, *replay, mode);
  std::printf("  %zu successful %s results; by true distance (eq. 2-3: Horn 2022):\n",
              samples.size(), std::string(core::RangingModeName(mode)).c_str());
  std::printf("  %9s %7s %10s %9s %8s %8s %8s\n", "x (m)", "n", "mean y/x", "eq.2 y/x", "sd (m)",
              "eq.3 sd", "y/x < 1");
  const auto bins = core::BinByDistance(
      samples, {5, 8, 11, 15, 20, 25, 30, 40, 50, 60, 70, 80, 90, 100, 120, 150, 200});
  for (const auto& bin : bins) {
    std::printf("  %4.0f-%-4.0f %7d %10.3f %9.3f %8.2f %8.2f %8.3f\n", bin.lo_m, bin.hi_m,
                bin.count, bin.mean_ratio, bin.eq2_ratio, bin.sd_m, bin.eq3_sd_m, bin.below_one);
  }
}

int RunSimulate(const SimulateOptions& options) {
  auto fail = [](const std::string& message) {
    std::fprintf(stderr, "rttloc simulate: %s\n", message.c_str());
    return 1;
  };
  auto mode = core::ParseRangingMode(options.mode);
  if (!mode) return fail("--mode: " + mode.error().message);
  if (!(options.seconds > 0.0)) return fail("--seconds: want a positive number");
  const bool surveying = options.survey_points > 0 || options.ap_to_ap;
  if (options.walks < (surveying ? 0 : 1) || options.walks > 1000) {
    return fail(surveying ? "--walks: want 0..1000" : "--walks: want 1..1000");
  }
  if (options.survey_points < 0) return fail("--survey: want a number of known points");
  if (!(options.dwell_s >= 0.25 && options.dwell_s <= 3600.0)) {
    return fail("--dwell: want 0.25..3600 s");
  }
  core::ScenarioOptions scenario_options;
  scenario_options.bw_mhz = options.bw_mhz;
  auto scenario = core::MakeScenario(options.scenario, scenario_options);
  if (!scenario) return fail(scenario.error().ToString());

  const std::filesystem::path out_dir = options.out_dir;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return fail("cannot create " + out_dir.string() + ": " + ec.message());

  core::Site site = scenario->site;
  if (options.no_offsets) site.offsets.clear();
  const std::string site_name = scenario->name + ".site.json";
  if (auto saved = core::SaveSite(site, out_dir / site_name); !saved) {
    return fail(saved.error().ToString());
  }
  std::printf("wrote %s: %zu APs, %zu obstacles, %zu known points, %zu offsets%s\n",
              (out_dir / site_name).c_str(), site.aps.size(), site.obstacles.size(),
              site.known_points.size(), site.offsets.size(),
              options.no_offsets ? " (--no-offsets: left out)" : "");

  const core::Site truth_site = scenario->site;
  const core::SimWorld world(std::move(*scenario), options.seed);
  auto write = [&](const core::DenseReplayOptions& replay_options, const std::string& suffix) {
    std::ostringstream text;
    auto stats = core::WriteDenseReplay(world, replay_options, text);
    if (!stats) return fail(stats.error().ToString());
    const std::string name = world.scenario().name + "-" + suffix + ".replay.jsonl";
    const std::string content = text.str();
    if (auto written = core::WriteFileText(out_dir / name, content); !written) {
      return fail(written.error().ToString());
    }
    std::printf("wrote %s: %.0f s, %d scans, %d range events, %ld results, %.1f MB\n",
                (out_dir / name).c_str(), stats->ranges * replay_options.range_period_s,
                stats->scans, stats->ranges, stats->results, content.size() / 1e6);
    if (options.stats) PrintStats(truth_site, content, name, *mode);
    return 0;
  };
  core::DenseReplayOptions replay_options;
  replay_options.seed = options.seed;
  replay_options.seconds = options.seconds;
  replay_options.mode = *mode;
  replay_options.burst_size = options.burst_size;
  replay_options.range_period_s = options.range_period_s;
  replay_options.site_file = site_name;
  for (int walk = 1; walk <= options.walks; ++walk) {
    replay_options.walk = walk;
    if (int status = write(replay_options, std::to_string(walk)); status != 0) return status;
  }
  if (options.survey_points > 0) {
    core::DenseReplayOptions survey = replay_options;
    survey.walk = 1001;  // its own noise stream, apart from the walks'
    survey.stops = core::KnownPointStops(world.scenario(), options.survey_points, options.seed,
                                         options.dwell_s);
    const std::string suffix = "survey" + std::to_string(survey.stops.size());
    if (int status = write(survey, suffix); status != 0) return status;
  }
  if (options.ap_to_ap) {
    core::DenseReplayOptions survey = replay_options;
    survey.walk = 1002;
    survey.stops = core::ApStops(world.scenario(), options.dwell_s);
    if (int status = write(survey, "ap-to-ap"); status != 0) return status;
  }
  return 0;
}

}  // namespace

void RegisterSimulate(CLI::App& app) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* command = app.add_subcommand(
      "simulate", "write a simulated site and dense replays of walks through it");
  command->add_option("--scenario", options->scenario, "boxstore or hotel")->required();
  command->add_option("--out", options->out_dir, "output folder (created if missing)")->required();
  command->add_option("--seconds", options->seconds, "length of each walk")->capture_default_str();
  command->add_option("--seed", options->seed, "seed of the world, the walks and the noise")
      ->capture_default_str();
  command->add_option("--walks", options->walks, "number of walks (replay files)")
      ->capture_default_str();
  command->add_flag("--no-offsets", options->no_offsets,
                    "leave the true offsets out of the site file (the ranges still carry them)");
  command->add_option("--mode", options->mode, "one_sided or two_sided")->capture_default_str();
  command->add_option("--bw-mhz", options->bw_mhz, "5 GHz AP bandwidth: 20, 40 or 80")
      ->capture_default_str();
  command->add_option("--burst-size", options->burst_size, "attempts per burst (1..31)")
      ->capture_default_str();
  command
      ->add_option("--range-period", options->range_period_s,
                   "seconds between ranging rounds (a NIC that ranges more slowly: 1)")
      ->capture_default_str();
  command
      ->add_option("--survey", options->survey_points,
                   "also write <scenario>-surveyN.replay.jsonl: the device held at N known "
                   "points chosen at random by the seed")
      ->capture_default_str();
  command->add_flag("--ap-to-ap", options->ap_to_ap,
                    "also write <scenario>-ap-to-ap.replay.jsonl: the device held at each AP in "
                    "turn, ranging to the others");
  command->add_option("--dwell", options->dwell_s, "seconds at each survey stop")
      ->capture_default_str();
  command->add_flag("--stats", options->stats,
                    "print range statistics by distance against Horn 2022 eq. 2-3");
  command->callback([options]() { CommandStatus() = RunSimulate(*options); });
}

}  // namespace rttloc::daemon
