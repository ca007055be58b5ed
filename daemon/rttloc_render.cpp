// rttloc render: runs a replay up to a time and draws the paper's Figure 7 as SVG: floor,
// obstacles, APs (responding green, ranged but silent magenta, known but not selected yellow), the
// posterior as a heat map, the estimate with its 68% circle and the truth.
#include <cstdio>
#include <string>

#include "core/evaluation.h"
#include "core/file_io.h"
#include "core/replay.h"
#include "core/replay_session.h"
#include "core/site.h"
#include "core/svg_map.h"
#include "daemon/config.h"
#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {
namespace {

struct RenderArgs {
  std::string site;
  std::string replay;
  std::string config;
  std::string svg;
  double at_s = 0.0;
};

int Fail(const std::string& message) {
  std::fprintf(stderr, "rttloc render: %s\n", message.c_str());
  return 1;
}

int Run(const RenderArgs& args) {
  Config config;
  if (!args.config.empty()) {
    auto loaded = LoadConfig(args.config);
    if (!loaded) return Fail(loaded.error().ToString());
    config = *loaded;
  }
  auto site = core::LoadSite(args.site);
  if (!site) return Fail(site.error().ToString());
  auto replay = core::LoadReplay(args.replay);
  if (!replay) return Fail(replay.error().ToString());
  if (args.at_s < 0.0 || args.at_s > replay->EndTime()) {
    char message[96];
    std::snprintf(message, sizeof(message), "--at %g s is outside the replay (0..%.2f s)",
                  args.at_s, replay->EndTime());
    return Fail(message);
  }
  const core::TruthTrack truth(replay->truth);
  auto session =
      core::ReplaySession::Create(*site, std::move(*replay), config.pipeline, config.locator);
  if (!session) return Fail(session.error().ToString());
  (*session)->RunUntil(args.at_s);
  const core::Pipeline& pipeline = (*session)->pipeline();
  const core::GridMap& grid = pipeline.grid();

  core::MapPicture picture;
  picture.site = &*site;
  const std::optional<core::Fix>& fix = pipeline.last_fix();
  picture.level = fix ? fix->level : grid.LevelId(0);
  const int level_index = std::max(0, grid.LevelIndex(picture.level));
  core::Heatmap heatmap;
  heatmap.origin_m = grid.origin();
  heatmap.cell_m = grid.cell_m();
  heatmap.nx = grid.nx();
  heatmap.ny = grid.ny();
  const auto values = pipeline.posterior().values();
  const size_t first = grid.Index(level_index, 0, 0);
  heatmap.values.assign(values.begin() + first, values.begin() + first + grid.cells_per_level());
  picture.heatmap = std::move(heatmap);
  char when[48];
  std::snprintf(when, sizeof(when), ", t = %.1f s", args.at_s);
  std::string title = site->name + when;
  if (fix) {
    picture.estimate_m = fix->position_m;
    picture.accuracy_m = fix->accuracy_m;
  }
  if (auto where = truth.TruthAt(args.at_s)) {
    picture.truth_m = where->position.head<2>();
    if (fix) {
      char error[48];
      std::snprintf(error, sizeof(error), ", error %.2f m",
                    core::HorizontalErrorM(fix->position_m, *where));
      title += error;
    }
  }
  picture.title = title;
  // As in the paper's Figure 7, the colours describe the latest answered ranging request: all the
  // results of one request arrive together, with one time.
  double answered_s = -1.0;
  for (const core::ApRecord& record : pipeline.aps().records()) {
    answered_s = std::max(answered_s, record.last_result_s.value_or(-1.0));
  }
  std::map<std::string, core::ApState> states;
  for (const core::ApRecord& record : pipeline.aps().records()) {
    core::ApState state = core::ApState::kUnusable;  // never heard: drawn as known, not selected
    if (answered_s >= 0.0 && record.last_result_s == answered_s) {
      state = record.last_status == core::RangeStatus::kSuccess ? core::ApState::kResponding
                                                                : core::ApState::kNotResponding;
    } else if (record.LastSeen()) {
      state = core::ApState::kCandidate;
    }
    core::MergeApState(states, site->aps[record.ap_index].id, state);
  }
  picture.aps = core::ApMarkersFromStates(*site, picture.level, states);
  if (auto written = core::WriteFileText(args.svg, core::RenderSvg(picture)); !written) {
    return Fail(written.error().ToString());
  }
  std::printf("wrote %s (%s)\n", args.svg.c_str(), title.c_str());
  return 0;
}

}  // namespace

void RegisterRender(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* command =
      app.add_subcommand("render", "draw the posterior, APs, estimate and truth at a time as SVG");
  command->add_option("--site", args->site, "site file (*.site.json)")->required();
  command->add_option("--replay", args->replay, "replay file (*.replay.jsonl)")->required();
  command->add_option("--at", args->at_s, "replay time in seconds")->required();
  command->add_option("--svg", args->svg, "SVG file to write")->required();
  command->add_option("--config", args->config, "rttlocd.conf with the engine settings");
  command->callback([args]() { CommandStatus() = Run(*args); });
}

}  // namespace rttloc::daemon
