// rttloc evaluate: runs the daemon's pipeline on replays on a virtual clock and reports the
// horizontal error against the replays' truth lines (DESIGN.md sec. 5).
#include <chrono>
#include <cstdio>
#include <fstream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/evaluation.h"
#include "core/file_io.h"
#include "core/offset_state.h"
#include "core/replay.h"
#include "core/replay_session.h"
#include "core/site.h"
#include "daemon/config.h"
#include "daemon/offset_book.h"
#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {
namespace {

std::set<core::MacAddress> ReplayBssids(const core::Replay& replay) {
  std::set<core::MacAddress> bssids;
  for (const core::ScanEvent& scan : replay.scans) {
    for (const core::ScanBss& bss : scan.bss) bssids.insert(bss.bssid);
  }
  for (const core::RangeEvent& range : replay.ranges) {
    for (const core::RangeResult& result : range.results) bssids.insert(result.bssid);
  }
  return bssids;
}

// How many of the BSSIDs a replay heard the site lists: none means the wrong site, and no fix.
size_t KnownBssids(const core::Site& site, const std::set<core::MacAddress>& heard) {
  size_t known = 0;
  for (const core::SiteAp& ap : site.aps) {
    for (const core::MacAddress& bssid : ap.bssids) known += heard.count(bssid);
  }
  return known;
}

struct EvaluateArgs {
  std::string site;
  std::vector<std::string> replays;
  std::string config;
  std::string method = "grid";
  bool no_ftm = false;
  std::string rssi;  // empty: the configuration's
  bool json = false;
  std::string trace;
  std::string offsets_trace;
  std::string state;       // rttlocd's offsets state file to start every replay from
  std::string save_state;  // where to write the offsets learned by the last replay
  bool chain = false;      // each replay starts from what the one before it ended with
};

double SteadyMs() {
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double, std::milli>(Clock::now().time_since_epoch()).count();
}

void PrintRow(const char* name, const core::ErrorStats& error, const core::LatencyStats& update) {
  std::printf("%-28s %7zu %8.2f %8.2f %8.2f %8.2f %8.2f %9.3f %9.3f\n", name, error.count,
              error.median, error.p90, error.p95, error.rms, error.max, update.median, update.p99);
}

int Run(const EvaluateArgs& args) {
  Config config;
  if (!args.config.empty()) {
    auto loaded = LoadConfig(args.config);
    if (!loaded) {
      std::fprintf(stderr, "rttloc evaluate: %s\n", loaded.error().ToString().c_str());
      return 1;
    }
    config = *loaded;
  }
  auto method = core::ParsePositionMethod(args.method);
  if (!method) {
    std::fprintf(stderr, "rttloc evaluate: --method: %s\n", method.error().message.c_str());
    return 1;
  }
  config.pipeline.method = *method;
  if (args.no_ftm) config.pipeline.ftm = core::FtmUse::kNo;
  if (!args.rssi.empty()) config.pipeline.rssi.use = *core::ParseRssiUse(args.rssi);
  if (auto valid = config.pipeline.Validate(); !valid) {
    std::fprintf(stderr, "rttloc evaluate: %s\n", valid.error().message.c_str());
    return 1;
  }
  auto site = core::LoadSite(args.site);
  if (!site) {
    std::fprintf(stderr, "rttloc evaluate: %s\n", site.error().ToString().c_str());
    return 1;
  }
  std::optional<core::OffsetState> stored;
  if (!args.state.empty()) {
    auto text = core::ReadFileText(args.state);
    if (!text) {
      std::fprintf(stderr, "rttloc evaluate: %s\n", text.error().ToString().c_str());
      return 1;
    }
    auto state = core::ParseOffsetState(*text, args.state);
    if (!state) {
      std::fprintf(stderr, "rttloc evaluate: %s\n", state.error().ToString().c_str());
      return 1;
    }
    if (state->site_name != site->name) {
      std::fprintf(stderr, "rttloc evaluate: %s: its offsets are for site \"%s\", not \"%s\"\n",
                   args.state.c_str(), state->site_name.c_str(), site->name.c_str());
      return 1;
    }
    stored = std::move(*state);
  }
  std::string state_source = args.state;  // names `stored` in log lines
  std::ofstream trace, offsets_trace;
  for (auto [stream, name] :
       {std::pair{&trace, &args.trace}, {&offsets_trace, &args.offsets_trace}}) {
    if (name->empty()) continue;
    stream->open(*name);
    if (!*stream) {
      std::fprintf(stderr, "rttloc evaluate: %s: cannot create\n", name->c_str());
      return 1;
    }
  }

  std::vector<double> all_errors, all_updates;
  // How often the truth lies within the reported 68% accuracy radius (ideally about 0.68).
  size_t scored_fixes = 0, within_accuracy = 0;
  auto fraction = [](size_t part, size_t whole) {
    return whole == 0 ? nlohmann::json(nullptr) : nlohmann::json(double(part) / double(whole));
  };
  nlohmann::json offsets = nlohmann::json::array();  // in use at the end of the last replay
  std::vector<core::LearnedOffset> last_offsets;
  core::OffsetState to_save;  // of the last replay
  const auto now_usec =
      static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count());
  nlohmann::json per_replay = nlohmann::json::array();
  if (!args.json) {
    std::printf("%-28s %7s %8s %8s %8s %8s %8s %9s %9s\n", "replay", "fixes", "median", "p90",
                "p95", "rms", "max", "upd_med", "upd_p99");
  }
  for (const std::string& path : args.replays) {
    auto replay = core::LoadReplay(path);
    if (!replay) {
      std::fprintf(stderr, "rttloc evaluate: %s\n", replay.error().ToString().c_str());
      return 1;
    }
    if (replay->truth.empty()) {
      std::fprintf(stderr, "rttloc evaluate: %s: no truth lines to evaluate against\n",
                   path.c_str());
      return 1;
    }
    if (const auto heard = ReplayBssids(*replay);
        !heard.empty() && KnownBssids(*site, heard) == 0) {
      std::fprintf(stderr,
                   "rttloc evaluate: warning: %s: none of its %zu BSSIDs is an AP of site \"%s\" "
                   "(is it the site the replay was made for?)\n",
                   path.c_str(), heard.size(), site->name.c_str());
    }
    auto session = core::ReplaySession::Create(*site, std::move(*replay), config.pipeline,
                                               config.locator, SteadyMs);
    if (!session) {
      std::fprintf(stderr, "rttloc evaluate: %s\n", session.error().ToString().c_str());
      return 1;
    }
    // As rttlocd keeps learned offsets (docs/daemon.md "Learned offsets"): each Wi-Fi device the
    // recording names starts from its own, and what was learned with one is kept for it.
    OffsetBook book(stored.value_or(core::OffsetState{site->name, 0, {}}), state_source);
    const auto stale_offsets = [&] {
      for (const core::StaleOffset& stale : (*session)->pipeline().TakeStaleOffsets()) {
        std::fprintf(stderr, "rttloc evaluate: warning: %s: %s\n", path.c_str(),
                     core::StaleOffsetMessage(stale).c_str());
      }
      for (const core::OffsetChange& change : (*session)->pipeline().TakeOffsetChanges()) {
        if (!offsets_trace) continue;
        nlohmann::json line = core::LearnedOffsetJson(change.offset);
        line["replay"] = path;
        line["t"] = change.t_s;
        line["first"] = change.first;
        offsets_trace << line.dump() << '\n';
      }
    };
    const auto sync = [&] {
      stale_offsets();  // before a device change forgets them
      const OffsetBook::Change change =
          book.Sync((*session)->device(), (*session)->pipeline(), now_usec);
      for (const std::string& warning : change.warnings) {
        std::fprintf(stderr, "rttloc evaluate: warning: %s: %s\n", path.c_str(), warning.c_str());
      }
      for (const std::string& info : change.infos) {
        std::fprintf(stderr, "rttloc evaluate: %s: %s\n", path.c_str(), info.c_str());
      }
    };
    sync();
    while ((*session)->RunToDeviceChange()) sync();
    stale_offsets();
    for (const core::Error& error : (*session)->radio_errors()) {
      std::fprintf(stderr, "rttloc evaluate: %s: %s\n", path.c_str(), error.ToString().c_str());
    }
    const std::vector<double> errors = (*session)->Errors();
    const core::ErrorStats error_stats = core::ComputeErrorStats(errors);
    const core::LatencyStats update_stats = core::ComputeLatencyStats((*session)->update_ms());
    all_errors.insert(all_errors.end(), errors.begin(), errors.end());
    all_updates.insert(all_updates.end(), (*session)->update_ms().begin(),
                       (*session)->update_ms().end());
    nlohmann::json item = core::EvaluationJson(error_stats, update_stats);
    item["replay"] = path;
    size_t replay_scored = 0, replay_within = 0;
    for (const core::ScoredFix& scored : (*session)->fixes()) {
      if (!scored.truth) continue;
      ++replay_scored;
      if (scored.error_m <= scored.fix.accuracy_m) ++replay_within;
    }
    scored_fixes += replay_scored;
    within_accuracy += replay_within;
    item["within_accuracy"] = fraction(replay_within, replay_scored);
    item["ranged"] = (*session)->pipeline().ftm_active();  // at the end ([Ranging] Ftm=auto)
    offsets = nlohmann::json::array();
    last_offsets = (*session)->pipeline().Offsets();
    to_save = book.ToSave((*session)->pipeline(), now_usec);
    if (args.chain) {  // as rttlocd restarting between the recordings would
      stored = to_save;
      state_source = "what " + path + " ended with";
    }
    for (const core::LearnedOffset& offset : last_offsets)
      offsets.push_back(core::LearnedOffsetJson(offset));
    item["offsets"] = offsets;
    nlohmann::json p0s = nlohmann::json::array();
    const core::Pipeline& pipeline = (*session)->pipeline();
    for (const core::StoredP0& p0 : core::StoreP0s(pipeline.site(), pipeline.RssiP0s())) {
      p0s.push_back({{"ap", p0.ap},
                     {"band", std::string(core::BandFamilyName(p0.family))},
                     {"p0_dbm", p0.p0_dbm},
                     {"sd_db", p0.sd_db},
                     {"n", p0.n}});
    }
    item["rssi_p0"] = p0s;
    item["rssi_used"] = (*session)->pipeline().counters().rssi_used;
    per_replay.push_back(item);
    if (!args.json) {
      const std::string name = std::filesystem::path(path).filename().string();
      PrintRow(name.c_str(), error_stats, update_stats);
    }
    if (trace) {
      for (const core::ScoredFix& scored : (*session)->fixes()) {
        nlohmann::json line = {{"replay", path},
                               {"t", scored.fix.t_s},
                               {"x", scored.fix.position_m.x()},
                               {"y", scored.fix.position_m.y()},
                               {"level", scored.fix.level},
                               {"accuracy_m", scored.fix.accuracy_m},
                               {"used", scored.fix.used.size()}};
        if (scored.truth) {
          line["truth"] = {scored.truth->position.x(), scored.truth->position.y()};
          line["error_m"] = scored.error_m;
        }
        trace << line.dump() << '\n';
      }
    }
  }
  if (!args.save_state.empty()) {
    if (auto written = core::WriteFileText(args.save_state, core::OffsetStateToJson(to_save));
        !written) {
      std::fprintf(stderr, "rttloc evaluate: %s\n", written.error().ToString().c_str());
      return 1;
    }
  }
  const core::ErrorStats total = core::ComputeErrorStats(all_errors);
  const core::LatencyStats total_updates = core::ComputeLatencyStats(all_updates);
  if (args.json) {
    nlohmann::json out = core::EvaluationJson(total, total_updates);
    out["method"] = args.method;
    out["within_accuracy"] = fraction(within_accuracy, scored_fixes);
    out["ftm"] = std::string(core::FtmUseName(config.pipeline.ftm));
    out["rssi"] = std::string(core::RssiUseName(config.pipeline.rssi.use));
    out["replays"] = per_replay;
    out["offsets"] = offsets;
    std::printf("%s\n", out.dump(1).c_str());
  } else {
    PrintRow("all", total, total_updates);
  }
  return 0;
}

}  // namespace

void RegisterEvaluate(CLI::App& app) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* command = app.add_subcommand(
      "evaluate", "run the pipeline on replays and report the error against their truth");
  command->add_option("--site", args->site, "site file (*.site.json)")->required();
  command->add_option("--replay", args->replays, "replay files (*.replay.jsonl)")
      ->required()
      ->expected(1, -1);
  command->add_option("--config", args->config, "rttlocd.conf to take the engine settings from");
  command
      ->add_option("--method", args->method,
                   "grid (the Bayesian grid), wls or ls (range baselines), nearest (the AP heard "
                   "loudest)")
      ->check(CLI::IsMember({"grid", "wls", "ls", "nearest"}));
  command->add_flag("--no-ftm", args->no_ftm,
                    "no ranging: position from scan levels alone (as [Ranging] Ftm=no)");
  command->add_option("--rssi", args->rssi, "which APs' scan levels the grid uses (as [Rssi] Use)")
      ->check(CLI::IsMember({"off", "unanswered", "all"}));
  command->add_flag("--json", args->json, "print one JSON object instead of a table");
  command->add_option("--trace", args->trace, "write every fix as a JSON line to this file");
  command->add_option("--offsets-trace", args->offsets_trace,
                      "write every change of a learned offset as a JSON line to this file");
  command->add_option("--state", args->state,
                      "start every replay from the offsets in this rttlocd state file that "
                      "are its Wi-Fi device's, as rttlocd does after a restart (with "
                      "--chain, only the first)");
  command->add_option("--save-state", args->save_state,
                      "write the offsets learned by the last replay as an rttlocd state file, "
                      "for its Wi-Fi device");
  command->add_flag("--chain", args->chain,
                    "start each replay from the offsets and P0s the one before it ended with, "
                    "as rttlocd restarting between them would (the first from --state, if any)");
  command->callback([args]() { CommandStatus() = Run(*args); });
}

}  // namespace rttloc::daemon
