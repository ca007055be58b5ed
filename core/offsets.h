// Range offsets keyed by (OUI, sub-band, mode). One-sided offsets are the AP's turn-around time
// (about SIFS: c x 16 us / 2 = 2398 m, plus a vendor excess); two-sided ones are a metre or two
// (Horn 2022 sec. 8). Subtract before the observation model.
#ifndef RTTLOC_CORE_OFFSETS_H_
#define RTTLOC_CORE_OFFSETS_H_

#include <compare>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/band.h"
#include "core/mac.h"
#include "core/ranging.h"

namespace rttloc::core {

inline constexpr double kSpeedOfLightMps = 299792458.0;
inline constexpr double kSifsUs = 16.0;
// c x SIFS / 2: the floor of every one-sided offset (Horn 2022 sec. 3).
inline constexpr double kSifsOffsetM = kSpeedOfLightMps * kSifsUs * 1e-6 / 2.0;

struct OffsetKey {
  Oui oui;
  SubBand band = SubBand::k5gLow;
  RangingMode mode = RangingMode::kOneSided;
  auto operator<=>(const OffsetKey&) const = default;
};

// "a0:b1:c2 2g4 one_sided", as log lines name a key.
std::string OffsetKeyText(const OffsetKey& key);

struct OffsetEntry {
  OffsetKey key;
  double offset_m = 0.0;
};

class OffsetTable {
 public:
  OffsetTable() = default;
  explicit OffsetTable(const std::vector<OffsetEntry>& entries);

  void Set(const OffsetKey& key, double offset_m) { offsets_[key] = offset_m; }
  std::optional<double> Find(const OffsetKey& key) const;
  std::vector<OffsetEntry> Entries() const;
  bool empty() const { return offsets_.empty(); }

 private:
  std::map<OffsetKey, double> offsets_;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_OFFSETS_H_
