// Wi-Fi bands and the sub-bands that one-sided offsets depend on (Horn 2022 sec. 9: DFS, lower and
// upper 5 GHz differ). Edges follow DESIGN.md sec. 3 and are applied to the primary 20 MHz
// channel's centre frequency, which is what scans report.
#ifndef RTTLOC_CORE_BAND_H_
#define RTTLOC_CORE_BAND_H_

#include <optional>
#include <string_view>

#include "core/result.h"

namespace rttloc::core {

enum class SubBand { k2g4, k5gLow, k5gDfs, k5gHigh, k6g };
// What selection groups by: an AP's BSSIDs in one family share a channel and range alike.
enum class BandFamily { k2g4, k5g, k6g };

inline constexpr SubBand kAllSubBands[] = {SubBand::k2g4, SubBand::k5gLow, SubBand::k5gDfs,
                                           SubBand::k5gHigh, SubBand::k6g};

// 2400-2500 -> 2g4; [5150, 5250) -> 5g-low; [5250, 5730] -> 5g-dfs; [5735, 5895] -> 5g-high;
// [5925, 7125] -> 6g. Anything else (including the 5730-5735 gap) is not a Wi-Fi channel we range.
std::optional<SubBand> SubBandFromFrequency(int freq_mhz);

// What an importer may write for a data set that does not record its channel: a Wi-Fi frequency
// and a bandwidth of 1..320 MHz, or an error naming which is wrong.
Result<void> CheckAssumedChannel(int freq_mhz, int bw_mhz);

BandFamily FamilyOf(SubBand sub_band);
bool IsDfs(SubBand sub_band);

std::string_view SubBandName(SubBand sub_band);  // "2g4", "5g-low", ...
Result<SubBand> ParseSubBand(std::string_view name);
std::string_view BandFamilyName(BandFamily family);  // "2.4GHz", "5GHz", "6GHz"
Result<BandFamily> ParseBandFamily(std::string_view name);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_BAND_H_
