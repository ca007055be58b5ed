#include "daemon/daemon.h"

#include <sys/epoll.h>
#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "core/recording_radio.h"
#include "core/site.h"
#include "daemon/snapshot.h"
#include "daemon/state_store.h"
#include "systemd/bus.h"
#include "systemd/log.h"
#include "systemd/notify.h"

#ifndef RTTLOC_VERSION
#define RTTLOC_VERSION "0.0.0"
#endif
#ifndef RTTLOC_SYSCONFDIR
#define RTTLOC_SYSCONFDIR "/etc"
#endif

namespace rttloc::daemon {

using core::ErrorCode;
using core::MakeError;
using core::Result;
using sd::Log;
using sd::LogLevel;

struct Daemon::Engine {
  std::unique_ptr<Backend> backend;
  std::unique_ptr<core::Pipeline> pipeline;
  std::unique_ptr<core::Locator> locator;
  double started_s = 0.0;  // backend clock
  std::optional<double> last_fix_s;
  std::optional<double> last_request_s;
  size_t fixes = 0;
  size_t radio_errors = 0;
  bool finished = false;
  int immediate_wakeups = 0;  // consecutive wakeups already due: a scheduling bug must not spin
  bool logged_levels_alone = false;                // Daemon::NoteLevelsAlone
  double levels_alone_logged_s = -1e300;           // backend clock
  std::unique_ptr<core::RecordingRadio> recorder;  // --record: between the backend and the locator
};

namespace {

constexpr double kHousekeepingS = 1.0;
constexpr double kErrorLogIntervalS = 10.0;
constexpr double kLevelsAloneLogIntervalS = 60.0;

std::filesystem::path Absolute(const std::filesystem::path& path,
                               const std::filesystem::path& base) {
  if (path.empty() || path.is_absolute()) return path;
  return (base / path).lexically_normal();
}

// The listening socket systemd passed as "nmea" (rttlocd-nmea.socket), if any. Other passed
// descriptors are not rttlocd's: closed, with a warning.
UniqueFd TakeInheritedNmeaSocket() {
  char** names = nullptr;
  const int count = sd_listen_fds_with_names(1, &names);
  UniqueFd nmea;
  for (int i = 0; i < count; ++i) {
    UniqueFd fd(SD_LISTEN_FDS_START + i);
    const std::string name = names != nullptr ? names[i] : "unknown";
    if (name == "nmea" && nmea.get() < 0) {
      nmea = std::move(fd);
    } else {
      Log(LogLevel::kWarning, "closing a descriptor systemd passed that is not rttlocd's (%s)",
          name.c_str());
    }
  }
  if (names != nullptr) {
    for (int i = 0; i < count; ++i) free(names[i]);
    free(names);
  }
  return nmea;
}

// The Locator's processing clock: how long each range event takes, for the debug log.
double ProcessingMs() { return static_cast<double>(sd::ClockUsec(CLOCK_MONOTONIC)) / 1000.0; }

std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

}  // namespace

std::string DefaultConfigPath() {
  // systemd's ConfigurationDirectory= sets this (a colon-separated list if there are several).
  if (const std::string first = FirstDirectory(std::getenv("CONFIGURATION_DIRECTORY"));
      !first.empty()) {
    return first + "/rttlocd.conf";
  }
  return std::string(RTTLOC_SYSCONFDIR) + "/rttloc/rttlocd.conf";
}

namespace {

std::string ConfigPath(const CommandLine& command_line) {
  return command_line.config_path.empty() ? DefaultConfigPath() : command_line.config_path;
}

// --record truncates its file at start: never one rttlocd reads or keeps, which would be lost.
Result<void> CheckRecordTarget(const std::string& record, const CommandLine& command_line,
                               const Config& config) {
  const std::pair<std::string, std::filesystem::path> inputs[] = {
      {"the recording --replay reads", config.daemon.replay},
      {"the site file", config.daemon.site},
      {"the configuration", ConfigPath(command_line)},
      {"the learned offsets' state file",
       OffsetStatePath(config.daemon, std::getenv("STATE_DIRECTORY"))},
  };
  for (const auto& [what, path] : inputs) {
    std::error_code ec;
    if (!path.empty() && std::filesystem::equivalent(record, path, ec)) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "--record " + record + ": that is " + what + "; record to another file");
    }
  }
  return core::Ok();
}

}  // namespace

Result<Config> LoadSettings(const CommandLine& command_line) {
  const std::string path = ConfigPath(command_line);
  Config config;
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    RTTLOC_ASSIGN_OR_RETURN(config, LoadConfig(path));
    const std::filesystem::path base = std::filesystem::absolute(path).parent_path();
    config.daemon.site = Absolute(config.daemon.site, base).string();
    config.daemon.replay = Absolute(config.daemon.replay, base).string();
    config.daemon.state_file = Absolute(config.daemon.state_file, base).string();
    config.daemon.nmea_socket = Absolute(config.daemon.nmea_socket, base).string();
  } else if (command_line.config_required) {
    return MakeError(ErrorCode::kNotFound, path + ": no such file");
  }
  const std::filesystem::path cwd = std::filesystem::current_path(ec);
  if (command_line.backend) config.daemon.backend = *command_line.backend;
  if (command_line.replay) config.daemon.replay = Absolute(*command_line.replay, cwd).string();
  if (command_line.site) config.daemon.site = Absolute(*command_line.site, cwd).string();
  if (command_line.bus) config.daemon.bus = *command_line.bus;
  if (command_line.speed) config.daemon.speed = *command_line.speed;
  return config;
}

Daemon::~Daemon() {
  io_watches_.clear();
  service_.reset();
  bus_.reset();
}

double Daemon::NowS() const { return static_cast<double>(loop_->NowUsec()) / 1e6; }

uint64_t Daemon::RealtimeUsec(double backend_s) const {
  const double host_s = engine_ ? engine_->backend->ToHost(backend_s) : backend_s;
  const double realtime_now_us = static_cast<double>(sd::ClockUsec(CLOCK_REALTIME));
  const double host_now_us = static_cast<double>(loop_->NowUsec());
  const double usec = realtime_now_us - (host_now_us - host_s * 1e6);
  return usec > 0 ? static_cast<uint64_t>(std::llround(usec)) : 0;
}

Result<std::unique_ptr<Daemon::Engine>> Daemon::StartEngine(const Config& config,
                                                            std::unique_ptr<Backend>* reuse) {
  std::unique_ptr<Backend> opened;
  if (!reuse || !*reuse) {
    RTTLOC_ASSIGN_OR_RETURN(opened, Backend::Open(config.daemon, NowS()));
  }
  Backend& backend = opened ? *opened : **reuse;
  RTTLOC_ASSIGN_OR_RETURN(core::Site site, ResolveSite(config.daemon));
  RTTLOC_ASSIGN_OR_RETURN(std::unique_ptr<core::Pipeline> pipeline,
                          core::Pipeline::Create(site, config.pipeline));
  // Nothing can fail from here: only now is a reused backend taken from the running engine.
  auto engine = std::make_unique<Engine>();
  core::Radio* radio = &backend.radio();
  if (record_out_ && !backend.is_replay()) {
    std::optional<core::ReplayHeader> header;
    if (!record_header_written_) {
      header =
          core::ReplayHeader{config.daemon.site, "rttlocd --record, backend " + backend.name()};
      record_header_written_ = true;
    }
    const std::optional<core::DeviceIdentity> identity = backend.DeviceIdentity();
    engine->recorder = std::make_unique<core::RecordingRadio>(
        backend.radio(), *record_out_, header,
        backend.device() || !identity ? std::string() : identity->name);
    radio = engine->recorder.get();
  }
  engine->locator =
      std::make_unique<core::Locator>(*pipeline, *radio, config.locator, ProcessingMs);
  engine->started_s = backend.ToBackend(NowS());
  engine->pipeline = std::move(pipeline);
  engine->backend = opened ? std::move(opened) : std::move(*reuse);
  return engine;
}

Result<void> Daemon::BecomeUnavailable(const core::Error& why, const Config& config) {
  std::string site_name;
  if (!config.daemon.site.empty()) {
    RTTLOC_ASSIGN_OR_RETURN(core::Site site, core::LoadSite(config.daemon.site));
    site_name = site.name;
  }
  engine_.reset();
  unavailable_ = why.message;
  unavailable_state_ = "unsupported";
  site_name_ = site_name;
  Log(LogLevel::kWarning, "%s", unavailable_.c_str());
  return core::Ok();
}

Result<std::unique_ptr<Daemon>> Daemon::Create(const CommandLine& command_line) {
  std::unique_ptr<Daemon> d(new Daemon());
  d->command_line_ = command_line;
  RTTLOC_ASSIGN_OR_RETURN(d->config_, LoadSettings(command_line));
  if (command_line.record) {
    RTTLOC_RETURN_IF_ERROR(CheckRecordTarget(*command_line.record, command_line, d->config_));
    d->record_out_ = std::make_unique<std::ofstream>(*command_line.record, std::ios::trunc);
    if (!*d->record_out_) {
      return MakeError(ErrorCode::kIo,
                       *command_line.record + ": cannot write the recording (--record)");
    }
    if (d->config_.daemon.backend == "replay") {
      Log(LogLevel::kWarning, "--record: the replay backend is not recorded (it is a recording)");
    }
  }
  RTTLOC_ASSIGN_OR_RETURN(d->loop_, sd::EventLoop::Create());
  d->inherited_nmea_ = TakeInheritedNmeaSocket();

  Result<std::unique_ptr<Engine>> engine = d->StartEngine(d->config_, nullptr);
  if (engine) {
    d->engine_ = std::move(*engine);
    d->site_name_ = d->engine_->pipeline->site().name;
  } else if (engine.error().code == ErrorCode::kUnsupported) {
    // No radio here: stay up and say so on the bus, with the site if one is configured.
    RTTLOC_RETURN_IF_ERROR(d->BecomeUnavailable(engine.error(), d->config_));
  } else {
    return engine.error();
  }

  Daemon* self = d.get();
  RTTLOC_ASSIGN_OR_RETURN(d->wake_, d->loop_->AddTimer([self] { self->Step(); }));
  RTTLOC_ASSIGN_OR_RETURN(d->sigterm_,
                          d->loop_->AddSignal(SIGTERM, [self] { self->loop_->Exit(0); }));
  RTTLOC_ASSIGN_OR_RETURN(d->sigint_,
                          d->loop_->AddSignal(SIGINT, [self] { self->loop_->Exit(0); }));
  RTTLOC_ASSIGN_OR_RETURN(d->sighup_,
                          d->loop_->AddSignal(SIGHUP, [self] { (void)self->Reload(); }));
  RTTLOC_RETURN_IF_ERROR(d->OpenNmeaFeed());
  RTTLOC_RETURN_IF_ERROR(d->SetUpBus());
  RTTLOC_ASSIGN_OR_RETURN(bool watchdog, d->loop_->EnableWatchdog());
  // Only now that start-up cannot fail (its errors are one line): the learned offsets.
  d->RestoreOffsets(nullptr);

  d->SyncIoWatches();
  d->Housekeeping(d->NowS());
  d->service_->Flush();
  d->Schedule();
  const std::string status = d->StatusLine();
  sd::NotifyReady(status);
  Log(LogLevel::kInfo, "rttlocd %s: %s backend, site '%s', %s bus%s; %s", RTTLOC_VERSION,
      d->config_.daemon.backend.c_str(), d->site_name_.c_str(), d->config_.daemon.bus.c_str(),
      watchdog ? ", watchdog on" : "", status.c_str());
  return d;
}

Result<void> Daemon::OpenNmeaFeed() {
  const DaemonOptions& settings = config_.daemon;
  if (inherited_nmea_.get() >= 0) {
    RTTLOC_ASSIGN_OR_RETURN(
        nmea_, NmeaFeed::Adopt(*loop_, std::move(inherited_nmea_), "passed by systemd"));
    Log(LogLevel::kInfo, "NMEA feed on the socket systemd passed (rttlocd-nmea.socket): %s",
        nmea_->path().c_str());
  }
  const bool same = nmea_ && (nmea_->adopted() || nmea_->path() == settings.nmea_socket);
  if (nmea_ && nmea_->adopted() && !settings.nmea_socket.empty()) {
    Log(LogLevel::kWarning, "[Daemon] NmeaSocket=%s is not used: systemd passed the NMEA socket",
        settings.nmea_socket.c_str());
  }
  if (!same) {
    nmea_.reset();
    if (settings.nmea_socket.empty()) return core::Ok();
    RTTLOC_ASSIGN_OR_RETURN(nmea_, NmeaFeed::Create(*loop_, settings.nmea_socket));
    Log(LogLevel::kInfo, "NMEA feed on %s (mode 0660)", settings.nmea_socket.c_str());
  }
  if (engine_ && !engine_->pipeline->site().georef) {
    Log(LogLevel::kWarning,
        "NMEA feed: site '%s' has no georef, so there is no latitude and longitude to send",
        site_name_.c_str());
  }
  return core::Ok();
}

Result<void> Daemon::SetUpBus() {
  RTTLOC_ASSIGN_OR_RETURN(bus_, sd::OpenBus(config_.daemon.bus));
  (void)sd_bus_set_description(bus_.get(), "rttlocd");
  sd::LocatorService::Handlers handlers;
  handlers.get_posterior = [this](uint32_t max_cells) { return Posterior(max_cells); };
  handlers.get_site = [this]() -> Result<std::string> {
    if (!engine_) return MakeError(ErrorCode::kUnsupported, unavailable_);
    return core::SiteToJson(engine_->pipeline->site());
  };
  handlers.get_offsets = [this]() -> Result<std::vector<sd::OffsetInfo>> {
    if (!engine_) return MakeError(ErrorCode::kUnsupported, unavailable_);
    return MakeOffsets(engine_->pipeline->Offsets());
  };
  handlers.get_rssi_levels = [this]() -> Result<std::vector<sd::RssiLevelInfo>> {
    if (!engine_) return MakeError(ErrorCode::kUnsupported, unavailable_);
    return MakeRssiLevels(*engine_->pipeline);
  };
  handlers.reload = [this]() { return Reload(); };
  handlers.forget_offsets = [this]() { return ForgetOffsets(); };
  RTTLOC_ASSIGN_OR_RETURN(service_, sd::LocatorService::Create(bus_.get(), *loop_, RTTLOC_VERSION,
                                                               std::move(handlers)));
  service_->SetManager(ManagerState(NowS()));
  // The objects exist; only now the name (DESIGN.md sec. 6), then READY=1.
  RTTLOC_RETURN_IF_ERROR(service_->RequestName());
  return core::Ok();
}

int Daemon::Run() {
  Result<int> code = loop_->Run();
  sd::NotifyStopping("stopping");
  if (!code) {
    SaveOffsets();
    Log(LogLevel::kError, "%s", code.error().ToString().c_str());
    return 1;
  }
  SaveOffsets();
  Log(LogLevel::kInfo, "stopping after %zu fixes", engine_ ? engine_->fixes : size_t{0});
  return *code;
}

void Daemon::Step() {
  const double host_now = NowS();
  wake_late_ms_ = (host_now - scheduled_wake_s_) * 1000.0;
  NoteDevice();
  SyncOffsets();
  if (engine_) {
    Engine& e = *engine_;
    const double now_s = e.backend->ToBackend(host_now);
    core::LocatorStep step = e.locator->Advance(now_s);
    NoteRanging();
    if (step.requests > 0) e.last_request_s = now_s;
    for (const core::Error& error : step.errors) {
      ++e.radio_errors;
      if (host_now - last_error_log_s_ >= kErrorLogIntervalS) {
        Log(LogLevel::kWarning, "radio: %s%s", error.ToString().c_str(),
            suppressed_errors_
                ? (" (and " + std::to_string(suppressed_errors_) + " more since the last report)")
                      .c_str()
                : "");
        last_error_log_s_ = host_now;
        suppressed_errors_ = 0;
      } else {
        ++suppressed_errors_;
      }
    }
    for (size_t i = 0; i < step.fixes.size(); ++i) {
      Publish(step.fixes[i], i < step.update_ms.size() ? step.update_ms[i] : NAN);
    }
    NoteLevelsAlone(now_s, !step.fixes.empty());
    for (const core::StaleOffset& stale : e.pipeline->TakeStaleOffsets()) {
      Log(LogLevel::kWarning, "%s", core::StaleOffsetMessage(stale).c_str());
    }
    for (const core::OffsetChange& change : e.pipeline->TakeOffsetChanges()) {
      if (change.first) Log(LogLevel::kInfo, "%s", core::FirstOffsetMessage(change).c_str());
    }
    if (!step.fixes.empty() && host_now >= next_housekeeping_s_ && !housekeeping_deferred_) {
      // Housekeeping can mean a hundred AP signals: let the fix's go out first (once: a fast
      // replay has a fix in every step).
      housekeeping_deferred_ = true;
      (void)wake_.ArmAt(loop_->NowUsec());
      SyncIoWatches();
      return;
    }
    if (e.backend->is_replay() && e.locator->Finished()) {
      if (e.backend->loops()) {
        e.backend->StartNextLoop();
        e.locator = std::make_unique<core::Locator>(*e.pipeline, e.backend->radio(),
                                                    config_.locator, ProcessingMs);
        Log(LogLevel::kInfo, "replay: the recording ended, round %d starts",
            e.backend->loop_count() + 1);
      } else if (!e.finished) {
        e.finished = true;
        Log(LogLevel::kInfo, "replay: the recording ended after %zu fixes; idle", e.fixes);
        next_housekeeping_s_ = host_now;
      }
    }
    SyncIoWatches();
  }
  if (host_now >= next_housekeeping_s_) Housekeeping(host_now);
  Schedule();
}

void Daemon::Publish(const core::Fix& fix, double update_ms) {
  Engine& e = *engine_;
  const sd::PositionFix published =
      MakePositionFix(fix, *e.pipeline, RealtimeUsec(fix.t_s), e.backend->truth());
  if (nmea_ && published.latitude_deg != sd::kUnknown) {
    NmeaFix nmea;
    nmea.utc_usec = published.timestamp_usec;
    nmea.latitude_deg = published.latitude_deg;
    nmea.longitude_deg = published.longitude_deg;
    if (published.altitude_m != sd::kUnknown) nmea.altitude_m = published.altitude_m;
    nmea.accuracy_m = published.accuracy_m;
    nmea.used_aps = published.used_aps;
    nmea_->Publish(nmea);
  }
  service_->PublishFix(published);
  e.last_fix_s = fix.t_s;
  ++e.fixes;
  if (sd::MaxLogLevel() >= LogLevel::kDebug) {
    Log(LogLevel::kDebug,
        "fix t=%.3f (%.2f, %.2f) level %d +-%.2f m from %zu ranges in %.2f ms, woke %.2f ms late",
        fix.t_s, fix.position_m.x(), fix.position_m.y(), fix.level, fix.accuracy_m, fix.used.size(),
        update_ms, wake_late_ms_);
  }
}

void Daemon::Housekeeping(double host_now_s) {
  next_housekeeping_s_ = host_now_s + kHousekeepingS;
  housekeeping_deferred_ = false;
  if (engine_) {
    Engine& e = *engine_;
    const double now_s = e.backend->ToBackend(host_now_s);
    service_->SetAccessPoints(MakeAccessPoints(*e.pipeline, now_s, config_.daemon.ap_forget_s,
                                               [this](double t_s) { return RealtimeUsec(t_s); }));
    if (core::DeviceRadio* device = e.backend->device()) service_->SetDevices(device->Devices());
  } else {
    service_->SetAccessPoints({});
    service_->SetDevices({});
  }
  service_->SetManager(ManagerState(host_now_s));
  if (host_now_s >= next_save_s_) {
    SaveOffsets();
    next_save_s_ = host_now_s + config_.daemon.save_interval_s;
  }
  const std::string status = StatusLine();
  if (status != last_status_) {
    sd::NotifyStatus(status);
    if (!last_status_.empty()) Log(LogLevel::kInfo, "%s", status.c_str());
    last_status_ = status;
  }
}

sd::ManagerInfo Daemon::ManagerState(double host_now_s) const {
  sd::ManagerInfo info;
  info.backend = config_.daemon.backend;
  info.site_name = site_name_;
  if (nmea_) {
    info.nmea_socket = nmea_->path().string();
    info.nmea_clients = static_cast<uint32_t>(nmea_->clients());
  }
  if (!engine_) {
    info.state = unavailable_state_;
    info.state_reason = unavailable_;
    return info;
  }
  const Engine& e = *engine_;
  info.georeferenced = e.pipeline->site().georef.has_value();
  if (auto identity = e.backend->DeviceIdentity()) info.device_identity = identity->name;
  info.scan_levels_only = !e.pipeline->ftm_active();
  if (const core::DeviceRadio* device = e.backend->device()) {
    const core::RadioHealth health = device->Health();
    // Without a device nothing is positioned, from scans or otherwise.
    if (health.availability == core::RadioAvailability::kNoDevice) info.scan_levels_only = false;
    // Without FTM ([Ranging] Ftm=no, or auto on a NIC that cannot range) it positions from its
    // scans.
    const bool scans_suffice =
        !e.pipeline->ftm_active() && health.availability == core::RadioAvailability::kUnsupported;
    if (health.availability != core::RadioAvailability::kAvailable && !scans_suffice) {
      info.state =
          health.availability == core::RadioAvailability::kNoDevice ? "no-device" : "unsupported";
      info.state_reason = health.reason;
      return info;
    }
  }
  if (e.finished) {
    info.state = "idle";
    info.state_reason = "the recording has ended";
    return info;
  }
  const double now_s = e.backend->ToBackend(host_now_s);
  const double timeout_s = config_.daemon.fix_timeout_s;
  if (e.last_fix_s && now_s - *e.last_fix_s <= timeout_s) {
    info.state = "ranging";
  } else if (now_s - e.started_s <= timeout_s) {
    info.state = "starting";
    info.state_reason = "waiting for the first fix";
  } else if (e.last_request_s && now_s - *e.last_request_s <= timeout_s) {
    info.state = "degraded";
    info.state_reason = e.last_fix_s ? Format("no fix for %.0f s", now_s - *e.last_fix_s)
                                     : std::string("no fix yet");
    if (e.radio_errors > 0)
      info.state_reason += ", " + std::to_string(e.radio_errors) + " radio errors";
  } else {
    info.state = "idle";
    info.state_reason = "no AP of the site heard";
  }
  return info;
}

std::string Daemon::StatusLine() const {
  const sd::ManagerInfo info = service_ ? service_->manager() : ManagerState(NowS());
  if (info.state != "ranging") return info.state + ": " + info.state_reason;
  const Engine& e = *engine_;
  const double now_s = e.backend->ToBackend(NowS());
  std::set<int> responding;
  for (const core::ApRecord& record : e.pipeline->aps().records()) {
    if (record.State(now_s, e.pipeline->options().selection.keep_alive_s) ==
        core::ApState::kResponding) {
      responding.insert(record.ap_index);
    }
  }
  const std::optional<core::Fix>& fix = e.pipeline->last_fix();
  std::string line = "ranging " + std::to_string(responding.size()) + " APs";
  if (fix) line += Format(", fix +-%.1f m", fix->accuracy_m);
  return line;
}

void Daemon::Schedule() {
  const double host_now = NowS();
  double wake_s = next_housekeeping_s_;
  if (engine_) {
    Engine& e = *engine_;
    if (std::optional<double> next = e.locator->NextWakeup()) {
      wake_s = std::min(wake_s, e.backend->ToHost(*next));
    }
    e.immediate_wakeups = wake_s <= host_now ? e.immediate_wakeups + 1 : 0;
    if (e.immediate_wakeups > 1000) {
      Log(LogLevel::kError, "the locator keeps asking to run at once; backing off 10 ms");
      wake_s = host_now + 0.01;
      e.immediate_wakeups = 0;
    }
  }
  scheduled_wake_s_ = wake_s;
  const double usec = std::max(0.0, wake_s * 1e6);
  if (auto armed = wake_.ArmAt(static_cast<uint64_t>(usec)); !armed) {
    Log(LogLevel::kError, "%s", armed.error().ToString().c_str());
  }
}

void Daemon::SyncIoWatches() {
  std::set<int> want;
  if (engine_ && engine_->backend->device()) {
    for (int fd : engine_->backend->device()->Fds()) want.insert(fd);
  }
  for (auto it = io_watches_.begin(); it != io_watches_.end();) {
    it = want.count(it->first) ? std::next(it) : io_watches_.erase(it);
  }
  for (int fd : want) {
    if (io_watches_.count(fd)) continue;
    // The callback reads, then lets the timer run the step: a step may drop this very watch.
    auto watch = loop_->AddIo(fd, EPOLLIN, [this, fd](uint32_t) {
      if (!engine_ || !engine_->backend->device()) return;
      engine_->backend->device()->OnReadable(fd, engine_->backend->ToBackend(NowS()));
      (void)wake_.ArmAt(loop_->NowUsec());
    });
    if (!watch) {
      Log(LogLevel::kError, "%s", watch.error().ToString().c_str());
      continue;
    }
    io_watches_.emplace(fd, std::move(*watch));
  }
}

void Daemon::RestoreOffsets(const core::OffsetState* carried) {
  state_path_.clear();
  saved_offsets_.clear();
  offsets_ = OffsetBook();
  next_save_s_ = NowS() + config_.daemon.save_interval_s;
  if (!engine_ || !config_.pipeline.self_calibration.enabled) return;
  state_path_ = OffsetStatePath(config_.daemon, std::getenv("STATE_DIRECTORY"));
  if (!state_path_.empty()) {
    const int64_t now_unix_s = static_cast<int64_t>(sd::ClockUsec(CLOCK_REALTIME) / 1'000'000);
    LoadedOffsets loaded = LoadOffsetState(state_path_, site_name_, now_unix_s);
    if (!loaded.warning.empty()) Log(LogLevel::kWarning, "%s", loaded.warning.c_str());
    if (!loaded.note.empty()) Log(LogLevel::kInfo, "%s", loaded.note.c_str());
    offsets_ = OffsetBook(std::move(loaded.state), state_path_.string());
  } else {
    Log(LogLevel::kInfo,
        "learned offsets are not kept across restarts (no [Calibration] StateFile= and no "
        "$STATE_DIRECTORY)");
    if (carried && carried->site_name == site_name_) {
      offsets_ = OffsetBook(*carried, "the previous configuration");
    }
  }
  saved_offsets_ = OffsetsFingerprint();
  SyncOffsets();
}

void Daemon::NoteRanging() {
  if (!engine_ || engine_->pipeline->options().ftm != core::FtmUse::kAuto) return;
  const bool ranging = engine_->pipeline->ftm_active();
  if (logged_ranging_ == ranging) return;
  const core::DeviceRadio* device = engine_->backend->device();
  const std::optional<core::RadioHealth> health =
      device ? std::optional(device->Health()) : std::nullopt;
  // Before an interface is found nothing can range, and nothing is scanned either.
  if (health && health->availability == core::RadioAvailability::kNoDevice) return;
  const bool first = !logged_ranging_;
  logged_ranging_ = ranging;
  if (!ranging) {
    const std::string why = health && !health->reason.empty() ? health->reason
                            : engine_->backend->is_replay()   ? "the recording holds no ranges"
                                                              : "the radio cannot range";
    Log(LogLevel::kInfo,
        "%s: positioning from scan levels alone, coarsely ([Ranging] Ftm=auto; Ftm=yes waits "
        "for ranging instead)",
        why.c_str());
  } else if (!first) {
    Log(LogLevel::kInfo, "the Wi-Fi device can range now: positioning from FTM ranges");
  }
}

void Daemon::NoteLevelsAlone(double now_s, bool had_fix) {
  if (!engine_ || !engine_->pipeline->ftm_active()) return;  // NoteRanging's case
  Engine& e = *engine_;
  const bool alone = e.pipeline->levels_alone();
  if (alone == e.logged_levels_alone || (alone && !had_fix)) return;
  if (now_s - e.levels_alone_logged_s < kLevelsAloneLogIntervalS) return;
  e.logged_levels_alone = alone;
  e.levels_alone_logged_s = now_s;
  if (alone) {
    Log(LogLevel::kInfo,
        "no FTM range usable in the last %g s or since the start ([Rssi] AnsweredWithinSec: no "
        "AP answers, or its offset is still being learned): positioning from scan levels alone, "
        "coarsely",
        e.pipeline->options().rssi.answered_within_s);
  } else {
    Log(LogLevel::kInfo, "FTM ranges are usable again: positioning from them");
  }
}

void Daemon::NoteDevice() {
  if (!engine_) return;
  const bool hardware = engine_->backend->device() != nullptr;
  if (!hardware && !engine_->backend->is_replay()) return;
  const std::optional<core::DeviceIdentity> device = engine_->backend->DeviceIdentity();
  if (!device || device == logged_device_) return;
  logged_device_ = device;
  if (!device->name.empty()) {
    Log(LogLevel::kInfo, "learned offsets are kept for Wi-Fi device '%s'", device->name.c_str());
  } else if (hardware) {  // (a recording that does not say is nothing to log)
    Log(LogLevel::kInfo,
        "the Wi-Fi device's driver does not say its name and firmware (%s): learned offsets are "
        "not tied to a device",
        device->unreadable.c_str());
  }
}

void Daemon::SyncOffsets() {
  if (!engine_ || !config_.pipeline.self_calibration.enabled) return;
  const bool known = offsets_.device().has_value();
  std::optional<std::string> device;
  if (auto identity = engine_->backend->DeviceIdentity()) device = identity->name;
  const OffsetBook::Change change =
      offsets_.Sync(device, *engine_->pipeline, sd::ClockUsec(CLOCK_REALTIME));
  for (const std::string& line : change.warnings) Log(LogLevel::kWarning, "%s", line.c_str());
  for (const std::string& line : change.infos) Log(LogLevel::kInfo, "%s", line.c_str());
  if (change.stored_changed) {
    // The former device's offsets go to disk now, before anything can be lost.
    SaveOffsets(/*force=*/true);
  } else if (!known && offsets_.device()) {
    saved_offsets_ = OffsetsFingerprint();
  }
}

std::string Daemon::OffsetsFingerprint() const {
  if (!engine_) return {};
  return core::OffsetStateToJson({site_name_, 0, {engine_->pipeline->Learned("", 0)}});
}

Result<uint32_t> Daemon::ForgetOffsets() {
  if (!engine_) return MakeError(ErrorCode::kUnsupported, unavailable_);
  if (!config_.pipeline.self_calibration.enabled) {
    return MakeError(ErrorCode::kUnsupported,
                     "nothing is learned here ([Calibration] SelfCalibration=no)");
  }
  const size_t forgotten = offsets_.Forget(*engine_->pipeline);
  SaveOffsets(/*force=*/true);
  Log(LogLevel::kInfo,
      "forgot %zu learned offsets (every Wi-Fi device's, on site '%s'), as Manager.ForgetOffsets "
      "asked: learning starts again",
      forgotten, site_name_.c_str());
  return static_cast<uint32_t>(forgotten);
}

void Daemon::SaveOffsets(bool force) {
  // Before the device is known nothing was learned, and the file stays as it is (unless it must
  // forget).
  if (!engine_ || state_path_.empty() || (!force && !offsets_.device())) return;
  const std::string now = OffsetsFingerprint();
  if (!force && now == saved_offsets_) return;
  Result<void> saved = SaveOffsetState(
      state_path_, offsets_.ToSave(*engine_->pipeline, sd::ClockUsec(CLOCK_REALTIME)));
  if (!saved) {
    if (!save_failing_) {
      Log(LogLevel::kWarning, "cannot save the learned offsets (trying again every %.0f s): %s",
          config_.daemon.save_interval_s, saved.error().ToString().c_str());
    }
    save_failing_ = true;
    return;
  }
  if (save_failing_) Log(LogLevel::kInfo, "saved the learned offsets to %s", state_path_.c_str());
  save_failing_ = false;
  saved_offsets_ = now;
  Log(LogLevel::kDebug, "saved %zu learned offsets to %s",
      core::PersistableOffsets(engine_->pipeline->Offsets()).size(), state_path_.c_str());
}

Result<sd::PosteriorGrid> Daemon::Posterior(uint32_t max_cells) const {
  if (!engine_) return MakeError(ErrorCode::kUnsupported, unavailable_);
  const core::Pipeline& pipeline = *engine_->pipeline;
  const std::optional<core::Fix>& fix = pipeline.last_fix();
  const int level_index = fix ? std::max(0, pipeline.grid().LevelIndex(fix->level)) : 0;
  sd::PosteriorGrid grid =
      DownsamplePosterior(pipeline.grid(), pipeline.posterior().values(), level_index,
                          std::min(max_cells, config_.daemon.max_posterior_cells));
  if (fix) grid.timestamp_usec = RealtimeUsec(fix->t_s);
  return grid;
}

Result<void> Daemon::Reload() {
  sd::NotifyReloading("reloading the configuration and the site");
  Log(LogLevel::kInfo, "reloading the configuration and the site");
  auto fail = [this](const core::Error& error) -> Result<void> {
    Log(LogLevel::kError, "reload failed, keeping the running configuration: %s",
        error.ToString().c_str());
    sd::NotifyReady(StatusLine());
    return error;
  };
  Result<Config> config = LoadSettings(command_line_);
  if (!config) return fail(config.error());
  // What was learned so far goes to disk first: the new pipeline reads it back from there.
  SaveOffsets();
  std::optional<core::OffsetState> carried;
  if (engine_) {
    carried = offsets_.ToSave(*engine_->pipeline, sd::ClockUsec(CLOCK_REALTIME));
  }
  // The same backend settings keep the running radio (a replay goes on where it was).
  const bool same_backend = engine_ && KeyOf(config->daemon) == KeyOf(config_.daemon);
  Result<std::unique_ptr<Engine>> engine =
      StartEngine(*config, same_backend ? &engine_->backend : nullptr);
  if (engine) {
    engine_ = std::move(*engine);
    site_name_ = engine_->pipeline->site().name;
    unavailable_.clear();
  } else if (engine.error().code == ErrorCode::kUnsupported) {
    if (auto unavailable = BecomeUnavailable(engine.error(), *config); !unavailable) {
      return fail(unavailable.error());
    }
  } else {
    return fail(engine.error());
  }
  config_ = std::move(*config);
  if (auto feed = OpenNmeaFeed(); !feed) {
    Log(LogLevel::kError, "reload: the NMEA feed is off: %s", feed.error().ToString().c_str());
  }
  RestoreOffsets(carried ? &*carried : nullptr);
  SyncIoWatches();
  Housekeeping(NowS());
  Schedule();
  sd::NotifyReady(StatusLine());
  Log(LogLevel::kInfo, "reloaded: %s backend, site '%s'", config_.daemon.backend.c_str(),
      site_name_.c_str());
  return core::Ok();
}

}  // namespace rttloc::daemon
