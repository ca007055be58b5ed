// rttloc import: converts public data sets into site and replay files (docs/datasets.md).
//   rttloc import rtt-walks <venue-folder>... --out <dir>
//   rttloc import uji-rtt-eval <folder> --out <dir>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "core/import/rtt_walks.h"
#include "core/import/uji_rtt_eval.h"
#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {
namespace {

struct RttWalksArgs {
  std::vector<std::string> venues;
  std::string out_dir;
};

int Fail(const std::string& message) {
  std::fprintf(stderr, "rttloc import: %s\n", message.c_str());
  return 1;
}

core::Result<void> CreateOutDir(const std::string& out_dir) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    return core::MakeError(core::ErrorCode::kIo,
                           out_dir + ": cannot create (" + ec.message() + ")");
  }
  return core::Ok();
}

// Imports every venue before writing anything, so bad input leaves no half-written output.
int RunRttWalks(const RttWalksArgs& args) {
  std::vector<core::RttWalksVenue> venues;
  for (const std::string& folder : args.venues) {
    auto venue = core::ImportRttWalksVenue(folder);
    if (!venue) return Fail(venue.error().ToString());
    for (const std::string& warning : venue->warnings) {
      std::fprintf(stderr, "rttloc import: warning: %s\n", warning.c_str());
    }
    venues.push_back(std::move(*venue));
  }
  if (auto made = CreateOutDir(args.out_dir); !made) return Fail(made.error().ToString());
  const std::filesystem::path out_dir = args.out_dir;
  for (const core::RttWalksVenue& venue : venues) {
    auto written = core::WriteRttWalksVenue(venue, out_dir);
    if (!written) return Fail(written.error().ToString());
    std::string dropped;
    for (const std::string& id : venue.dropped_aps) dropped += (dropped.empty() ? "" : " ") + id;
    std::printf("%s: %zu APs kept, %zu dropped%s%s%s; %zu walks, %zu epochs, %zu ranges -> %s\n",
                venue.name.c_str(), venue.site.aps.size(), venue.dropped_aps.size(),
                dropped.empty() ? "" : " (", dropped.c_str(), dropped.empty() ? "" : ")",
                venue.walks.size(), venue.epochs, venue.ranges,
                (out_dir / venue.site_file).string().c_str());
  }
  return 0;
}

struct UjiArgs {
  std::string folder;
  std::string out_dir;
};

int RunUji(const UjiArgs& args) {
  auto data = core::ImportUjiRttEval(args.folder);
  if (!data) return Fail(data.error().ToString());
  if (auto made = CreateOutDir(args.out_dir); !made) return Fail(made.error().ToString());
  auto written = core::WriteUjiRttEval(*data, args.out_dir);
  if (!written) return Fail(written.error().ToString());
  for (const core::UjiScene* scene : {&data->ranging, &data->lab}) {
    std::printf("%s: %zu APs -> %s\n", scene->site.name.c_str(), scene->site.aps.size(),
                (std::filesystem::path(args.out_dir) / scene->site_file).string().c_str());
    for (const core::UjiRecording& recording : scene->recordings) {
      std::printf("  %s: %zu points, %zu ranges, %zu failed -> %s\n", recording.source.c_str(),
                  recording.points, recording.ranges, recording.failures,
                  recording.replay_file.c_str());
    }
  }
  std::printf("lab layout: the 12 true distances fit to %.2g m RMS\n", data->lab_layout_rms_m);
  return 0;
}

}  // namespace

void RegisterImport(CLI::App& app) {
  CLI::App* command =
      app.add_subcommand("import", "convert a public data set into site and replay files");
  command->require_subcommand(1);

  auto args = std::make_shared<RttWalksArgs>();
  CLI::App* rtt_walks = command->add_subcommand(
      "rtt-walks",
      "the two-sided RTT walks of github.com/haiyaoyu/RTT-Indoor-localization-data-set: each "
      "venue folder becomes <venue>.site.json and one <venue>-<walk>.replay.jsonl per walk CSV");
  rtt_walks->add_option("venue", args->venues, "venue folder(s): AP_idx*.csv and walk CSVs")
      ->required();
  rtt_walks->add_option("--out", args->out_dir, "output folder (created if missing)")->required();
  rtt_walks->callback([args]() { CommandStatus() = RunRttWalks(*args); });

  auto uji = std::make_shared<UjiArgs>();
  CLI::App* uji_command = command->add_subcommand(
      "uji-rtt-eval",
      "the static two-sided ranges of github.com/matey97/evaluation-wifi-rtt: the 01/02 files "
      "become uji-ranging.site.json with one replay each, the 04 files uji-lab.site.json with "
      "one replay per point (the layout solved from the true distances)");
  uji_command->add_option("folder", uji->folder, "the data set's folder (01_*.csv .. 04_*.csv)")
      ->required();
  uji_command->add_option("--out", uji->out_dir, "output folder (created if missing)")->required();
  uji_command->callback([uji]() { CommandStatus() = RunUji(*uji); });
}

}  // namespace rttloc::daemon
