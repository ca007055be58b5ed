// The daemon's state file for offsets learned while running (core/self_calibration.h): what one
// run learned, for the next run on the same site. Pure codec; the daemon writes it atomically
// (daemon/state_store.h). Format: docs/formats.md, "Offsets state".
#ifndef RTTLOC_CORE_OFFSET_STATE_H_
#define RTTLOC_CORE_OFFSET_STATE_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"
#include "core/self_calibration.h"

namespace rttloc::core {

// Version 2 added `device`; version 1 files are still read (their device is unknown).
inline constexpr int kOffsetStateVersion = 2;

// Bounds a stored offset must keep: the calibrator's own search range for one-sided keys
// (0..3000 m), a generous device offset for two-sided ones.
inline constexpr double kStoredOneSidedMinM = 0.0, kStoredOneSidedMaxM = 3000.0;
inline constexpr double kStoredTwoSidedMaxAbsM = 100.0;
inline constexpr double kStoredMaxSdM = 1000.0;

struct OffsetState {
  std::string site_name;      // offsets belong to one site (Site::name)
  std::string device;         // and to one Wi-Fi device (DeviceRadio::Identity); empty: unknown
  uint64_t written_usec = 0;  // CLOCK_REALTIME when written
  std::vector<LearnedOffset> offsets;
};

// What is worth keeping of a pipeline's offsets: the ones learned here (initialised, learned or
// restored), not the site's nor a bare prior.
std::vector<LearnedOffset> PersistableOffsets(const std::vector<LearnedOffset>& offsets);

// One JSON object, newline-terminated; doubles round-trip exactly.
std::string OffsetStateToJson(const OffsetState& state);

// Strict: anything but a well-formed version-1 or -2 file is an error naming `source` and what is
// wrong (empty, truncated, not JSON, wrong format or version, a bad or duplicated key, a number out
// of range, an unknown key).
Result<OffsetState> ParseOffsetState(std::string_view text, const std::string& source);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_OFFSET_STATE_H_
