// rttlocd: the rttloc daemon (DESIGN.md sec. 5). Publishes the device's indoor position on D-Bus
// as org.rttloc.Locator1; see docs/daemon.md and docs/dbus-api.md.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <string>

#include "daemon/config.h"
#include "daemon/daemon.h"
#include "systemd/log.h"

#ifndef RTTLOC_VERSION
#define RTTLOC_VERSION "0.0.0"
#endif

namespace {

using rttloc::daemon::CommandLine;

std::string CheckBus(const std::string& text) {
  if (text == "system" || text == "session" || text.find(':') != std::string::npos) return {};
  return "want system, session or a D-Bus address such as unix:path=/run/x/bus";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rttlocd: indoor positioning from Wi-Fi round-trip times, published on D-Bus"};
  CommandLine command_line;
  std::string backend, replay, site, bus, log_level = "info";
  double speed = 1.0;
  bool print_config = false, version = false;
  app.add_option("--config", command_line.config_path,
                 "configuration file (default: " + rttloc::daemon::DefaultConfigPath() + ")");
  CLI::Option* backend_option = app.add_option("--backend", backend, "where ranges come from")
                                    ->check(CLI::IsMember({"nl80211", "replay", "sim"}));
  CLI::Option* replay_option = app.add_option("--replay", replay, "recording for --backend replay");
  std::string record;
  CLI::Option* record_option = app.add_option(
      "--record", record, "write what the backend reports (scans, ranges) as a replay");
  CLI::Option* site_option = app.add_option("--site", site, "site file (*.site.json)");
  CLI::Option* bus_option =
      app.add_option("--bus", bus, "system, session or a D-Bus address")->check(CheckBus);
  CLI::Option* speed_option = app.add_option("--speed", speed, "replay or simulation pace")
                                  ->check(CLI::Range(0.01, 1000.0));
  app.add_option("--log-level", log_level, "err, warning, notice, info or debug")
      ->check(CLI::IsMember({"err", "warning", "notice", "info", "debug"}));
  app.add_flag("--print-config", print_config, "print the effective configuration and exit");
  app.add_flag("--version", version, "print the version and exit");
  CLI11_PARSE(app, argc, argv);

  if (version) {
    std::printf("rttlocd %s\n", RTTLOC_VERSION);
    return 0;
  }
  rttloc::sd::SetLogIdent("rttlocd");
  rttloc::sd::LogLevel level = rttloc::sd::LogLevel::kInfo;
  rttloc::sd::ParseLogLevel(log_level, &level);
  rttloc::sd::SetMaxLogLevel(level);
  command_line.config_required = !command_line.config_path.empty();
  if (*backend_option) command_line.backend = backend;
  if (*replay_option) command_line.replay = replay;
  if (*record_option) command_line.record = record;
  if (*site_option) command_line.site = site;
  if (*bus_option) command_line.bus = bus;
  if (*speed_option) command_line.speed = speed;

  if (print_config) {
    auto config = rttloc::daemon::LoadSettings(command_line);
    if (!config) {
      rttloc::sd::Log(rttloc::sd::LogLevel::kError, "%s", config.error().message.c_str());
      return 1;
    }
    const std::string path = command_line.config_path.empty() ? rttloc::daemon::DefaultConfigPath()
                                                              : command_line.config_path;
    std::error_code ec;
    if (std::filesystem::exists(path, ec)) {
      std::printf("# read %s", path.c_str());
      for (const auto& drop_in : rttloc::daemon::ConfigDropIns(path)) {
        std::printf(", %s", drop_in.c_str());
      }
      std::printf("\n");
    } else {
      std::printf("# no %s: the built-in defaults\n", path.c_str());
    }
    std::fputs(rttloc::daemon::FormatConfig(*config).c_str(), stdout);
    return 0;
  }
  auto daemon = rttloc::daemon::Daemon::Create(command_line);
  if (!daemon) {
    rttloc::sd::Log(rttloc::sd::LogLevel::kError, "%s", daemon.error().message.c_str());
    return 1;
  }
  return (*daemon)->Run();
}
