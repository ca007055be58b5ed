// The recorder behind `rttlocd --record FILE`: a Radio that passes everything through to the one it
// wraps and writes each scan and range event it reports in the replay format (DESIGN.md sec. 4),
// so a real session becomes test data for `--backend replay` and `rttloc evaluate`. When the
// wrapped radio is a DeviceRadio (nl80211), its descriptors, devices and health pass through too.
// A device event goes before the events of each Wi-Fi device the radio chooses (or of the one
// named for the simulator).
#ifndef RTTLOC_CORE_RECORDING_RADIO_H_
#define RTTLOC_CORE_RECORDING_RADIO_H_

#include <optional>
#include <ostream>
#include <string>

#include "core/device.h"
#include "core/radio.h"
#include "core/replay.h"

namespace rttloc::core {

class RecordingRadio final : public DeviceRadio {
 public:
  // Writes the header at once, unless nullopt (appending to a recording already begun, as after a
  // reload); `out` must outlive the recorder (it is flushed after each event). `device` names the
  // Wi-Fi device of a radio that is not a DeviceRadio ("rttloc sim"); empty: none.
  RecordingRadio(Radio& inner, std::ostream& out, const std::optional<ReplayHeader>& header,
                 std::string device = {});

  RadioCapabilities Capabilities() const override { return inner_.Capabilities(); }
  Result<void> StartRanging(const RangeRequest& request, double now_s) override {
    return inner_.StartRanging(request, now_s);
  }
  Result<void> StartScan(double now_s) override { return inner_.StartScan(now_s); }
  bool RangingInFlight() const override { return inner_.RangingInFlight(); }
  std::optional<double> NextEventTime() const override { return inner_.NextEventTime(); }
  std::vector<RadioEvent> Poll(double now_s) override;
  bool Finished() const override { return inner_.Finished(); }
  bool ScansExhausted() const override { return inner_.ScansExhausted(); }

  std::vector<int> Fds() const override { return device_ ? device_->Fds() : std::vector<int>{}; }
  void OnReadable(int fd, double now_s) override {
    if (device_) device_->OnReadable(fd, now_s);
  }
  std::vector<DeviceInfo> Devices() const override {
    return device_ ? device_->Devices() : std::vector<DeviceInfo>{};
  }
  RadioHealth Health() const override { return device_ ? device_->Health() : RadioHealth{}; }
  std::optional<DeviceIdentity> Identity() const override {
    return device_ ? device_->Identity() : std::optional<DeviceIdentity>({fixed_device_, ""});
  }

  size_t events_written() const { return written_; }

 private:
  Radio& inner_;
  DeviceRadio* device_;
  std::ostream& out_;
  ReplayWriter writer_;
  std::optional<double> last_t_s_;
  std::string fixed_device_;    // the constructor's `device`
  std::string written_device_;  // of the last device event written
  size_t written_ = 0;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_RECORDING_RADIO_H_
