// rttlocd.conf (DESIGN.md sec. 7): strict INI through inih. Every key has a unit in its name, a
// default, and a line in etc/rttlocd.conf; an unknown section or key, a key set twice, or a bad
// value is an error naming file, line and key.
#ifndef RTTLOC_DAEMON_CONFIG_H_
#define RTTLOC_DAEMON_CONFIG_H_

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/locator.h"
#include "core/pipeline.h"
#include "core/result.h"

namespace rttloc::daemon {

// The [Daemon] section: what rttlocd runs on and where it publishes (DESIGN.md sec. 5).
struct DaemonOptions {
  std::string backend = "nl80211";  // nl80211 | replay | sim
  std::string site;         // site file; empty: the sim scenario's, or the replay's header's
  std::string replay;       // recording for the replay backend
  bool replay_loop = true;  // start the recording again at its end
  double speed = 1.0;       // replay and sim clock against real time
  std::string sim_scenario = "boxstore";
  int sim_seed = 1;
  int sim_walk = 1;
  bool sim_ftm_responders = true;  // no: the simulated APs are legacy ones, ranged one-sided
  std::string interface;        // nl80211: the Wi-Fi interface to range with; empty: the first able
  std::string bus = "system";   // system | session | a D-Bus address
  double fix_timeout_s = 10.0;  // ranging without a fix for this long: degraded
  double ap_forget_s = 60.0;    // an AccessPoint object goes when unseen for this long
  uint32_t max_posterior_cells = 250'000;  // cap on GetPosterior's max_cells
  // The NMEA feed (daemon/nmea_feed.h): the Unix socket to listen on (empty: none, unless
  // systemd passes one).
  std::string nmea_socket;
  // [Calibration]: where learned offsets persist (empty: $STATE_DIRECTORY/offsets.json, else
  // nowhere) and how often they are saved when they changed.
  std::string state_file;
  double save_interval_s = 60.0;
};

struct Config {
  core::PipelineOptions pipeline;
  core::LocatorOptions locator;
  DaemonOptions daemon;
};

// Parses INI text; keys not given keep their defaults. The result is validated.
core::Result<Config> ParseConfig(std::string_view text, const std::string& source);
// Reads `path`, then its drop-ins: every `*.conf` file in the folder `path` + ".d", in name order
// (as systemd's `foo.conf.d/`). A drop-in's key overrides the same key before it; within one file
// a key set twice is still an error. Without `path`, its drop-ins are not read.
core::Result<Config> LoadConfig(const std::filesystem::path& path);
// The drop-ins LoadConfig reads after `path`, in order.
std::vector<std::filesystem::path> ConfigDropIns(const std::filesystem::path& path);

// Every key with its value, one "[Section] Key=value" line each, in a fixed order: for
// `--print-config`, and for tests comparing configurations.
std::string FormatConfig(const Config& config);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_CONFIG_H_
