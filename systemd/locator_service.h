// The D-Bus service of rttlocd (DESIGN.md sec. 6; systemd/org.rttloc.Locator1.xml is the source
// of truth, docs/dbus-api.md the manual): the ObjectManager and the Manager at the root, the
// Position object, one Device object per Wi-Fi interface and one AccessPoint object per site BSSID
// in view. The service holds plain values that the daemon sets; it knows nothing of the pipeline.
// Changes are batched: whatever is set during one loop iteration goes out as one
// PropertiesChanged per object (after timesyncd's deferred emission), so a fix is one
// PropertiesChanged on the Position object followed by one Updated signal.
#ifndef RTTLOC_SYSTEMD_LOCATOR_SERVICE_H_
#define RTTLOC_SYSTEMD_LOCATOR_SERVICE_H_

#include <sys/types.h>

#include <cfloat>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/device.h"
#include "core/result.h"
#include "systemd/event_loop.h"
#include "systemd/sd_ptr.h"

namespace rttloc::sd {

// GeoClue's sentinel for an unknown value (its Altitude); used for every unknown double.
inline constexpr double kUnknown = -DBL_MAX;

struct ManagerInfo {
  std::string state = "starting";  // starting|no-device|unsupported|idle|ranging|degraded
  std::string state_reason;        // a sentence when the state is not ranging or idle
  std::string backend;
  std::string site_name;
  bool georeferenced = false;
  std::string device_identity;    // core::DeviceIdentity::name of the device it ranges with
  bool scan_levels_only = false;  // positions from scan levels alone: no ranging
  std::string nmea_socket;        // where the NMEA feed listens; empty: no feed
  uint32_t nmea_clients = 0;

  bool operator==(const ManagerInfo&) const = default;
};

// What a simulation or recording knows about where the device really was (never from hardware).
struct TruthInfo {
  double x_m = 0.0;
  double y_m = 0.0;
  int level = 0;
  double error_m = 0.0;  // horizontal distance from the fix
};

struct PositionFix {
  uint64_t timestamp_usec = 0;  // CLOCK_REALTIME of the measurement
  double x_m = 0.0;             // site frame (DESIGN.md sec. 4), metres
  double y_m = 0.0;
  double z_m = 0.0;  // absolute height in the site frame
  int level = 0;
  double accuracy_m = 0.0;  // radius holding 68% of the posterior mass
  double latitude_deg = kUnknown;
  double longitude_deg = kUnknown;
  double altitude_m = kUnknown;
  uint32_t used_aps = 0;
  std::optional<double> source_time_s;  // the backend's clock (a replay's t)
  std::optional<TruthInfo> truth;
};

struct AccessPointInfo {
  std::string hex12;    // the object path's last element
  std::string address;  // "a0:b1:c2:00:00:01"
  std::string id;       // the site's AP id
  uint32_t frequency_mhz = 0;
  double x_m = 0.0, y_m = 0.0, z_m = 0.0;  // site frame, z absolute
  int level = 0;
  std::string band;  // sub-band: "2g4", "5g-low", ...; "" before a scan names the channel
  double offset_m = kUnknown;
  std::string offset_source;    // of the offset now used for its key: site|prior|...; "" before one
  uint64_t last_seen_usec = 0;  // CLOCK_REALTIME; 0: never
  double last_range_m = kUnknown;
  std::string state;  // responding|not-responding|candidate|unusable

  bool operator==(const AccessPointInfo&) const = default;
};

// One offset key's state (core/self_calibration.h's LearnedOffset, as text).
struct OffsetInfo {
  std::string oui;   // "a0:b1:c2"
  std::string band;  // sub-band
  std::string mode;  // one_sided|two_sided
  double offset_m = 0.0;
  double sd_m = 0.0;
  uint64_t n = 0;       // ranges that informed it
  uint32_t places = 0;  // 10 m cells its fixes were at (docs/formats.md, "places")
  std::string source;   // site|prior|initialised|learned|restored
  bool mismatch = false;
};

// A level at 1 m (P0) the RSSI model learned (core/rssi_calibration.h), as the state file keeps it.
struct RssiLevelInfo {
  std::string ap;    // the site AP's id; "*": the band family's common P0
  std::string band;  // band family: 2.4GHz|5GHz|6GHz
  double p0_dbm = 0.0;
  double sd_db = 0.0;
  uint64_t n = 0;  // levels that informed it
};

// A posterior for maps: one level, downsampled, row-major from the min corner.
struct PosteriorGrid {
  int level = 0;
  double origin_x_m = 0.0, origin_y_m = 0.0;
  double cell_m = 0.0;
  uint32_t width = 0, height = 0;
  std::vector<double> values;  // probability mass per cell
  uint64_t timestamp_usec = 0;
};

class LocatorService {
 public:
  struct Handlers {
    std::function<core::Result<PosteriorGrid>(uint32_t max_cells)> get_posterior;
    std::function<core::Result<std::string>()> get_site;
    std::function<core::Result<std::vector<OffsetInfo>>()> get_offsets;
    std::function<core::Result<std::vector<RssiLevelInfo>>()> get_rssi_levels;
    // Called only for callers allowed to change state (root and the daemon's own user).
    std::function<core::Result<void>()> reload;
    // The same; how many learned offsets were forgotten.
    std::function<core::Result<uint32_t>()> forget_offsets;
  };

  // Registers the objects on `bus` (not yet the name) and attaches the bus to `loop`.
  static core::Result<std::unique_ptr<LocatorService>> Create(sd_bus* bus, EventLoop& loop,
                                                              std::string version,
                                                              Handlers handlers);
  ~LocatorService();
  LocatorService(const LocatorService&) = delete;
  LocatorService& operator=(const LocatorService&) = delete;

  // Requests org.rttloc.Locator1, after the objects exist (DESIGN.md sec. 6).
  core::Result<void> RequestName();

  void SetManager(const ManagerInfo& info);
  void PublishFix(const PositionFix& fix);
  // The objects present from now on: new ones are announced (InterfacesAdded), missing ones
  // withdrawn (InterfacesRemoved), changed ones get PropertiesChanged with the changed names.
  void SetAccessPoints(std::vector<AccessPointInfo> aps);
  void SetDevices(std::vector<core::DeviceInfo> devices);
  // Emits what is pending now rather than in the next iteration.
  void Flush();

  const ManagerInfo& manager() const { return manager_; }
  const std::optional<PositionFix>& fix() const { return fix_; }
  size_t access_point_count() const { return aps_.size(); }

  // For the vtable trampolines.
  struct Access;

 private:
  LocatorService(sd_bus* bus, std::string version, Handlers handlers);
  void MarkDirty();

  sd_bus* bus_;
  std::string version_;
  Handlers handlers_;
  uid_t own_uid_;
  ManagerInfo manager_;
  std::optional<PositionFix> fix_;
  std::map<std::string, AccessPointInfo> aps_;  // by hex12; nodes stay put (find callbacks)
  std::map<int, core::DeviceInfo> devices_;     // by ifindex
  std::set<std::string> manager_changed_;
  bool fix_changed_ = false;
  std::vector<PositionFix> updates_;  // Updated signals to emit, in order
  std::map<std::string, std::set<std::string>> ap_changed_;
  std::map<int, std::set<std::string>> device_changed_;
  Deferred flush_;
  std::vector<SdBusSlotPtr> slots_;
};

}  // namespace rttloc::sd

#endif  // RTTLOC_SYSTEMD_LOCATOR_SERVICE_H_
