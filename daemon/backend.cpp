#include "daemon/backend.h"

#include <algorithm>

#include "core/replay_radio.h"
#include "core/sim/scenario.h"
#include "core/sim/sim_radio.h"
#include "nl80211/nl80211_radio.h"
#include "nl80211/transport.h"

namespace rttloc::daemon {

using core::ErrorCode;
using core::MakeError;
using core::Result;

namespace {

core::Replay Shifted(const core::Replay& replay, double shift_s) {
  core::Replay out = replay;
  for (core::ScanEvent& e : out.scans) e.t_s += shift_s;
  for (core::RangeEvent& e : out.ranges) e.t_s += shift_s;
  for (core::TruthEvent& e : out.truth) e.t_s += shift_s;
  for (core::DeviceEvent& e : out.devices) e.t_s += shift_s;
  return out;
}

double FirstTime(const core::Replay& replay) {
  double first = replay.EndTime();
  if (!replay.scans.empty()) first = std::min(first, replay.scans.front().t_s);
  if (!replay.ranges.empty()) first = std::min(first, replay.ranges.front().t_s);
  if (!replay.truth.empty()) first = std::min(first, replay.truth.front().t_s);
  return first;
}

}  // namespace

BackendKey KeyOf(const DaemonOptions& o) {
  return BackendKey{o.backend, o.replay,   o.site,     o.sim_scenario, o.interface,
                    o.speed,   o.sim_seed, o.sim_walk, o.replay_loop,  o.sim_ftm_responders};
}

Result<core::Site> ResolveSite(const DaemonOptions& options) {
  if (!options.site.empty()) return core::LoadSite(options.site);
  if (options.backend == "sim") {
    RTTLOC_ASSIGN_OR_RETURN(core::Scenario scenario, core::MakeScenario(options.sim_scenario));
    return scenario.site;
  }
  if (options.backend == "replay") {
    if (options.replay.empty()) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "the replay backend needs a recording (--replay)");
    }
    RTTLOC_ASSIGN_OR_RETURN(core::Replay replay, core::LoadReplay(options.replay));
    const std::filesystem::path site = core::ReplaySitePath(replay, options.replay);
    if (site.empty()) {
      return MakeError(ErrorCode::kInvalidArgument,
                       options.replay + ": the header names no site; give one with --site");
    }
    return core::LoadSite(site);
  }
  return MakeError(
      ErrorCode::kInvalidArgument,
      "the " + options.backend + " backend needs a site file (--site or [Daemon] Site=)");
}

Result<std::unique_ptr<Backend>> Backend::Open(const DaemonOptions& options, double host_now_s) {
  std::unique_ptr<Backend> backend(new Backend());
  backend->name_ = options.backend;
  backend->host_start_s_ = host_now_s;
  backend->speed_ = options.speed;
  if (options.backend == "sim") {
    core::SimRadioOptions sim;
    sim.seed = static_cast<uint64_t>(options.sim_seed);
    sim.walk = options.sim_walk;
    sim.ftm_responders = options.sim_ftm_responders;
    sim.start_time_s = host_now_s;
    RTTLOC_ASSIGN_OR_RETURN(std::unique_ptr<core::SimRadio> radio,
                            core::MakeSimRadio(options.sim_scenario, {}, sim));
    backend->backend_start_s_ = host_now_s;
    backend->truth_ = radio.get();
    backend->radio_ = std::move(radio);
    return backend;
  }
  if (options.backend == "replay") {
    if (options.replay.empty()) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "the replay backend needs a recording (--replay)");
    }
    RTTLOC_ASSIGN_OR_RETURN(core::Replay replay, core::LoadReplay(options.replay));
    // Scans alone are a recording too: that of a NIC without an FTM initiator.
    if (replay.ranges.empty() && replay.scans.empty()) {
      return MakeError(ErrorCode::kInvalidArgument,
                       options.replay + ": no scan or range events to replay");
    }
    backend->backend_start_s_ = FirstTime(replay);
    backend->replay_period_s_ = replay.EndTime() - backend->backend_start_s_ + 1.0;
    backend->replay_ = std::move(replay);
    backend->loop_ = options.replay_loop;
    backend->MakeReplayRadio();
    return backend;
  }
  if (options.backend == "nl80211") {
    nl80211::Nl80211Options nl;
    nl.interface = options.interface;
    auto radio = std::make_unique<nl80211::Nl80211Radio>(nl80211::MakeNetlinkChannelFactory(), nl,
                                                         host_now_s);
    backend->backend_start_s_ = host_now_s;
    backend->speed_ = 1.0;  // hardware keeps real time
    backend->device_ = radio.get();
    backend->radio_ = std::move(radio);
    return backend;
  }
  return MakeError(ErrorCode::kInvalidArgument, "unknown backend '" + options.backend + "'");
}

void Backend::MakeReplayRadio() {
  core::Replay round = Shifted(*replay_, loop_index_ * replay_period_s_);
  truth_track_ = std::make_unique<core::TruthTrack>(round.truth);
  truth_ = round.truth.empty() ? nullptr : truth_track_.get();
  auto radio = std::make_unique<core::ReplayRadio>(std::move(round));
  replay_radio_ = radio.get();
  radio_ = std::move(radio);
}

std::optional<core::DeviceIdentity> Backend::DeviceIdentity() const {
  if (device_) return device_->Identity();
  if (!replay_radio_) return core::DeviceIdentity{"rttloc sim", ""};
  return core::DeviceIdentity{replay_radio_->device(), ""};
}

void Backend::StartNextLoop() {
  if (!replay_) return;
  ++loop_index_;
  MakeReplayRadio();
}

}  // namespace rttloc::daemon
