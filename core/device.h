// The hardware side of the Radio port: a Radio backed by real Wi-Fi devices (the nl80211 backend)
// that the daemon's event loop drives. Passive like every Radio (DESIGN.md sec. 8): it names the
// file descriptors to watch; the host calls OnReadable(fd, now) when one is readable and then
// Locator::Advance(now), which Polls the events that reading produced. Deadlines (a ranging
// request's timeout, a scan that never completes) are reported through Radio::NextEventTime, so
// the Locator wakes for them too and Poll(now) handles them. It also describes its devices for the
// D-Bus Device objects (DESIGN.md sec. 6) and says whether it can range at all, for the Manager's
// State (no-device, unsupported).
#ifndef RTTLOC_CORE_DEVICE_H_
#define RTTLOC_CORE_DEVICE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/mac.h"
#include "core/radio.h"

namespace rttloc::core {

// As published in the Device objects' State property.
enum class DeviceState {
  kRanging,      // up, an FTM initiator, and the one the radio ranges with
  kIdle,         // up and able to range, not in use
  kDown,         // the interface is down (or rfkilled)
  kUnsupported,  // no FTM initiator (scans only)
};

inline std::string_view DeviceStateName(DeviceState state) {
  switch (state) {
    case DeviceState::kRanging:
      return "ranging";
    case DeviceState::kIdle:
      return "idle";
    case DeviceState::kDown:
      return "down";
    case DeviceState::kUnsupported:
      return "unsupported";
  }
  return "unsupported";
}

struct DeviceInfo {
  int ifindex = 0;   // the D-Bus object is Device/<ifindex>
  std::string name;  // "wlan0"
  MacAddress address;
  uint32_t wiphy = 0;
  bool ftm_initiator = false;
  uint32_t max_peers = 0;                  // FTM peers per request
  std::vector<std::string> bandwidths;     // FTM bandwidths offered: "20", "40", "80", "160", ...
  std::vector<std::string> ranging_modes;  // RangingModeName()s offered ("two_sided", "one_sided")
  DeviceState state = DeviceState::kUnsupported;

  bool operator==(const DeviceInfo&) const = default;
};

// Whether the radio can range, and if not why (a sentence for logs and STATUS=).
enum class RadioAvailability { kAvailable, kNoDevice, kUnsupported };

struct RadioHealth {
  RadioAvailability availability = RadioAvailability::kAvailable;
  std::string reason;  // empty when available
};

// What one-sided offsets depend on besides the APs: the driver and firmware of the interface a
// radio ranges with.
struct DeviceIdentity {
  std::string name;        // "iwlwifi 72.daa05125.0"; empty when they cannot be read
  std::string unreadable;  // why `name` is empty ("ETHTOOL_GDRVINFO on wlan0: ..."), or empty

  bool operator==(const DeviceIdentity&) const = default;
};

class DeviceRadio : public Radio {
 public:
  // Descriptors to watch for readability; may change after OnReadable or Poll (the host re-reads).
  virtual std::vector<int> Fds() const = 0;
  // Reads what is pending on `fd` without blocking; events become available to Poll.
  virtual void OnReadable(int fd, double now_s) = 0;
  virtual std::vector<DeviceInfo> Devices() const = 0;
  virtual RadioHealth Health() const = 0;
  // The identity of the interface it ranges with; nullopt until one is chosen.
  virtual std::optional<DeviceIdentity> Identity() const = 0;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_DEVICE_H_
