// rttlocd's wiring (DESIGN.md sec. 1, 5-7): one sd-event loop drives the Locator in real time
// (its NextWakeup becomes a timer, a hardware radio's descriptors become I/O sources), publishes
// every fix and the AP table through the D-Bus service, keeps the Manager's State and the service
// manager's STATUS= current, and reloads configuration and site on SIGHUP or Manager.Reload.
// Start-up order: configuration, site and backend (bad input stops here with one line), then the
// loop and signals, the bus and its objects, the name, READY=1.
#ifndef RTTLOC_DAEMON_DAEMON_H_
#define RTTLOC_DAEMON_DAEMON_H_

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "core/locator.h"
#include "core/offset_state.h"
#include "core/pipeline.h"
#include "core/result.h"
#include "daemon/backend.h"
#include "daemon/config.h"
#include "daemon/nmea_feed.h"
#include "daemon/offset_book.h"
#include "systemd/event_loop.h"
#include "systemd/locator_service.h"

namespace rttloc::daemon {

// What the command line says; each given option overrides the configuration file's key.
struct CommandLine {
  std::string config_path;  // empty: $CONFIGURATION_DIRECTORY/rttlocd.conf or the built-in path
  bool config_required = false;  // --config given: the file must exist
  std::optional<std::string> backend, replay, site, bus;
  std::optional<double> speed;
  std::optional<std::string> record;  // --record FILE: what the backend reports, as a replay
};

// The configuration file's path when the command line names none.
std::string DefaultConfigPath();
// Reads the configuration (built-in defaults when the default file does not exist) and applies the
// command line. Relative Site= and Replay= paths are taken from the configuration file's folder
// (also when a drop-in sets them), command-line ones from the working directory.
core::Result<Config> LoadSettings(const CommandLine& command_line);

class Daemon {
 public:
  static core::Result<std::unique_ptr<Daemon>> Create(const CommandLine& command_line);
  ~Daemon();
  // Runs until SIGTERM or SIGINT; the exit code.
  int Run();

 private:
  struct Engine;
  Daemon() = default;

  // A pipeline on `config`'s site and a backend: a new one, or `*reuse` (taken only on success).
  core::Result<std::unique_ptr<Engine>> StartEngine(const Config& config,
                                                    std::unique_ptr<Backend>* reuse);
  // Reads the learned offsets of the state file, or without one takes `carried` (the previous
  // pipeline's, on a reload) when the site is the same; logs what it found. The running pipeline
  // gets those of its Wi-Fi device once the backend knows it (SyncOffsets).
  void RestoreOffsets(const core::OffsetState* carried);
  // Gives the pipeline its device's offsets once the device is known, and when it changes keeps
  // the former's and saves them (daemon/offset_book.h).
  void SyncOffsets();
  // Logs the hardware backend's Wi-Fi device when it becomes known or changes.
  void NoteDevice();
  // Logs when [Ranging] Ftm=auto turns to positioning from scan levels alone, and back.
  void NoteRanging();
  // Logs when, while ranging, fixes come from scan levels alone because no range has been usable
  // for [Rssi] AnsweredWithinSec, and when ranges are usable again; a line a minute of the
  // backend's clock (`now_s`) at most.
  void NoteLevelsAlone(double now_s, bool had_fix);
  // Manager.ForgetOffsets: every device's learned offsets, in the pipeline and on disk; how many.
  core::Result<uint32_t> ForgetOffsets();
  // Writes the learned offsets to the state file if they changed since it was read or written, or
  // (`force`) in any case.
  void SaveOffsets(bool force = false);
  // The persistable offsets of the running pipeline, as compared between saves.
  std::string OffsetsFingerprint() const;
  // No radio here (`why`): no engine, the configured site's name kept for SiteName.
  core::Result<void> BecomeUnavailable(const core::Error& why, const Config& config);
  core::Result<void> SetUpBus();
  // Opens the NMEA feed on the socket systemd passed (rttlocd-nmea.socket), else on [Daemon]
  // NmeaSocket (or closes it when the key is empty) unless the running one already is that; warns
  // when the site has no georef to give it positions.
  core::Result<void> OpenNmeaFeed();
  double NowS() const;
  uint64_t RealtimeUsec(double backend_s) const;
  void Step();
  void Housekeeping(double host_now_s);
  void Schedule();
  void SyncIoWatches();
  // `update_ms`: how long the pipeline took over the fix's ranges.
  void Publish(const core::Fix& fix, double update_ms);
  core::Result<void> Reload();
  std::string StatusLine() const;
  sd::ManagerInfo ManagerState(double host_now_s) const;
  core::Result<sd::PosteriorGrid> Posterior(uint32_t max_cells) const;

  CommandLine command_line_;
  Config config_;
  std::unique_ptr<std::ofstream> record_out_;  // --record
  bool record_header_written_ = false;
  std::unique_ptr<sd::EventLoop> loop_;
  std::unique_ptr<Engine> engine_;
  std::string site_name_;    // also without an engine (unsupported backend)
  std::string unavailable_;  // why there is no engine
  std::string unavailable_state_ = "unsupported";
  sd::SdBusPtr bus_;
  std::unique_ptr<sd::LocatorService> service_;
  std::unique_ptr<NmeaFeed> nmea_;
  UniqueFd inherited_nmea_;  // the NMEA socket systemd passed, until the feed adopts it
  sd::Timer wake_;
  std::map<int, sd::IoWatch> io_watches_;
  sd::SignalWatch sigterm_, sigint_, sighup_;
  double next_housekeeping_s_ = 0.0;
  bool housekeeping_deferred_ = false;  // by one loop turn, after a fix
  double scheduled_wake_s_ = 0.0;       // for the debug log: how late the loop woke
  double wake_late_ms_ = 0.0;
  std::string last_status_;
  std::filesystem::path state_path_;  // learned offsets; empty: not persisted
  std::string saved_offsets_;         // OffsetsFingerprint() when last read or written
  OffsetBook offsets_;  // every device's learned offsets; which one the pipeline holds
  std::optional<core::DeviceIdentity> logged_device_;
  std::optional<bool> logged_ranging_;
  double next_save_s_ = 0.0;   // host clock
  bool save_failing_ = false;  // one warning per run of failures
  double last_error_log_s_ = -1e9;
  size_t suppressed_errors_ = 0;
};

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_DAEMON_H_
