// rttlocd's backends (DESIGN.md sec. 1, 5): where ranges come from and on what clock. replay plays
// a recording at real-time pace (or `Speed` times it), starting again at its end when asked; sim
// runs the built-in simulator closed loop, its walk starting at the host's clock; nl80211 ranges
// with the machine's Wi-Fi interface (nl80211/nl80211_radio.h, a core::DeviceRadio whose
// descriptors the daemon's loop watches) in real time. Each backend has its own clock: the loop's
// clock (CLOCK_BOOTTIME seconds) maps to it by an offset and a speed (1 for hardware).
#ifndef RTTLOC_DAEMON_BACKEND_H_
#define RTTLOC_DAEMON_BACKEND_H_

#include <memory>
#include <optional>
#include <string>

#include "core/device.h"
#include "core/evaluation.h"
#include "core/radio.h"
#include "core/replay.h"
#include "core/replay_radio.h"
#include "core/result.h"
#include "core/site.h"
#include "daemon/config.h"

namespace rttloc::daemon {

// The settings that make a backend: a reload that changes none of them keeps the running radio.
struct BackendKey {
  std::string backend, replay, site, sim_scenario, interface;
  double speed = 1.0;
  int sim_seed = 1, sim_walk = 1;
  bool replay_loop = true;
  bool sim_ftm_responders = true;
  bool operator==(const BackendKey&) const = default;
};
BackendKey KeyOf(const DaemonOptions& options);

class Backend {
 public:
  // Opens the backend `options` name at host time `host_now_s`. A kUnsupported error means "no
  // radio here" (the daemon stays up and says so); others are bad input. A hardware backend that
  // finds no device opens fine and says so through DeviceRadio::Health.
  static core::Result<std::unique_ptr<Backend>> Open(const DaemonOptions& options,
                                                     double host_now_s);

  const std::string& name() const { return name_; }
  core::Radio& radio() { return *radio_; }
  // Set for hardware radios (the event loop watches their descriptors).
  core::DeviceRadio* device() { return device_; }
  const core::TruthSource* truth() const { return truth_; }
  // The Wi-Fi device its ranges come from (core::DeviceRadio::Identity): nl80211's once an
  // interface is chosen (nullopt before), "rttloc sim" for the simulator, a replay's device events
  // (empty when the recording does not say).
  std::optional<core::DeviceIdentity> DeviceIdentity() const;

  double ToBackend(double host_s) const {
    return backend_start_s_ + (host_s - host_start_s_) * speed_;
  }
  double ToHost(double backend_s) const {
    return host_start_s_ + (backend_s - backend_start_s_) / speed_;
  }
  double speed() const { return speed_; }

  bool is_replay() const { return replay_.has_value(); }
  bool loops() const { return loop_; }
  int loop_count() const { return loop_index_; }
  // A replay's next round: the same recording shifted to start just after the previous one ended.
  void StartNextLoop();

 private:
  Backend() = default;
  void MakeReplayRadio();

  std::string name_;
  std::unique_ptr<core::Radio> radio_;
  core::DeviceRadio* device_ = nullptr;
  core::ReplayRadio* replay_radio_ = nullptr;  // radio_ of the replay backend
  const core::TruthSource* truth_ = nullptr;
  double host_start_s_ = 0.0, backend_start_s_ = 0.0, speed_ = 1.0;
  std::optional<core::Replay> replay_;
  double replay_period_s_ = 0.0;  // one round: the recording's span plus a second
  int loop_index_ = 0;
  bool loop_ = false;
  std::unique_ptr<core::TruthTrack> truth_track_;
};

// The site a backend runs on: `options.site` if given, else the sim scenario's own site, else the
// site the replay's header names (nl80211 needs one given). Errors name the file.
core::Result<core::Site> ResolveSite(const DaemonOptions& options);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_BACKEND_H_
