// The daemon's state file for offsets learned while running (core/self_calibration.h): what one
// run learned, for the next run on the same site. Pure codec; the daemon writes it atomically
// (daemon/state_store.h). Format: docs/formats.md, "Offsets state".
#ifndef RTTLOC_CORE_OFFSET_STATE_H_
#define RTTLOC_CORE_OFFSET_STATE_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/band.h"
#include "core/result.h"
#include "core/rssi_calibration.h"
#include "core/self_calibration.h"
#include "core/site.h"

namespace rttloc::core {

// Version 4 adds each offset's places; version 3 keeps offsets per Wi-Fi device; version 2 held
// one device's, version 1 one unknown device's. All are still read, the first two as a file of one
// device; an offset from before version 4 counts as learned at kMostOffsetPlaces.
inline constexpr int kOffsetStateVersion = 4;
// The devices a file remembers; the least recently written goes first.
inline constexpr size_t kMaxStoredDevices = 8;

// Bounds a stored offset must keep: the calibrator's own search range for one-sided keys
// (0..3000 m), a generous device offset for two-sided ones.
inline constexpr double kStoredOneSidedMinM = 0.0, kStoredOneSidedMaxM = 3000.0;
inline constexpr double kStoredTwoSidedMaxAbsM = 100.0;
inline constexpr double kStoredMaxSdM = 1000.0;
// An RSSI P0 must be a level at 1 m some Wi-Fi device could report.
inline constexpr double kStoredMinP0Dbm = -120.0, kStoredMaxP0Dbm = 30.0;
inline constexpr double kStoredMaxP0SdDb = 100.0;

// An RSSI model P0 learned with a device (core/rssi_calibration.h), under the site's AP id rather
// than its index, so that it survives an edit of the site's AP list.
struct StoredP0 {
  std::string ap;  // the site AP's id; "*": the band family's common P0
  BandFamily family = BandFamily::k5g;
  double p0_dbm = 0.0;
  double sd_db = 0.0;
  size_t n = 0;
};
std::vector<StoredP0> StoreP0s(const Site& site, const std::vector<LearnedP0>& p0s);
// Those of `stored` whose AP the site still has, by index.
std::vector<LearnedP0> RestorableP0s(const Site& site, const std::vector<StoredP0>& stored);

// One-sided offsets depend on the initiator's timing as well as the AP's, and levels on its
// receiver: each Wi-Fi device has its own (DeviceIdentity::name; empty: unknown, as for a replay
// without device lines).
struct DeviceOffsets {
  std::string device;
  uint64_t written_usec = 0;  // CLOCK_REALTIME when this device's offsets were last written
  std::vector<LearnedOffset> offsets;
  std::vector<StoredP0> rssi_p0;
};

struct OffsetState {
  std::string site_name;               // offsets belong to one site (Site::name)
  uint64_t written_usec = 0;           // CLOCK_REALTIME when written
  std::vector<DeviceOffsets> devices;  // at most one entry per device
};

// The offsets to start `device` from: its own; else, for a known device, an unknown one's (a
// version-1 file, an unnamed replay's); for an unknown device, the most recently written. Null:
// none.
const DeviceOffsets* FindDeviceOffsets(const OffsetState& state, const std::string& device);
DeviceOffsets* FindDeviceOffsets(OffsetState& state, const std::string& device);

// Makes `offsets`' persistable ones and `rssi_p0` `device`'s, written at `written_usec` (replacing
// its entry), and forgets the least recently written devices beyond kMaxStoredDevices.
void PutDeviceOffsets(OffsetState& state, const std::string& device, uint64_t written_usec,
                      const std::vector<LearnedOffset>& offsets,
                      std::vector<StoredP0> rssi_p0 = {});
void PutDeviceOffsets(OffsetState& state, DeviceOffsets entry);

// What is worth keeping of a pipeline's offsets: the ones learned here (initialised, learned or
// restored), not the site's nor a bare prior.
std::vector<LearnedOffset> PersistableOffsets(const std::vector<LearnedOffset>& offsets);

// One JSON object, newline-terminated; doubles round-trip exactly.
std::string OffsetStateToJson(const OffsetState& state);
// One learned offset as the state file keeps it (and `rttloc evaluate --json` reports it):
// {"oui", "band", "mode", "offset_m", "sd_m", "n", "source", "mismatch"}.
nlohmann::json LearnedOffsetJson(const LearnedOffset& offset);

// Strict: anything but a well-formed version-1, -2 or -3 file is an error naming `source` and what
// is wrong (empty, truncated, not JSON, wrong format or version, a bad or duplicated key or device,
// a number out of range, an unknown key).
Result<OffsetState> ParseOffsetState(std::string_view text, const std::string& source);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_OFFSET_STATE_H_
