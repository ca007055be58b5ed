#include "core/band.h"

#include <string>

namespace rttloc::core {

std::optional<SubBand> SubBandFromFrequency(int freq_mhz) {
  if (freq_mhz >= 2400 && freq_mhz <= 2500) return SubBand::k2g4;
  if (freq_mhz >= 5150 && freq_mhz < 5250) return SubBand::k5gLow;
  if (freq_mhz >= 5250 && freq_mhz <= 5730) return SubBand::k5gDfs;
  if (freq_mhz >= 5735 && freq_mhz <= 5895) return SubBand::k5gHigh;
  if (freq_mhz >= 5925 && freq_mhz <= 7125) return SubBand::k6g;
  return std::nullopt;
}

BandFamily FamilyOf(SubBand sub_band) {
  switch (sub_band) {
    case SubBand::k2g4:
      return BandFamily::k2g4;
    case SubBand::k5gLow:
    case SubBand::k5gDfs:
    case SubBand::k5gHigh:
      return BandFamily::k5g;
    case SubBand::k6g:
      return BandFamily::k6g;
  }
  return BandFamily::k5g;
}

bool IsDfs(SubBand sub_band) { return sub_band == SubBand::k5gDfs; }

std::string_view SubBandName(SubBand sub_band) {
  switch (sub_band) {
    case SubBand::k2g4:
      return "2g4";
    case SubBand::k5gLow:
      return "5g-low";
    case SubBand::k5gDfs:
      return "5g-dfs";
    case SubBand::k5gHigh:
      return "5g-high";
    case SubBand::k6g:
      return "6g";
  }
  return "?";
}

Result<SubBand> ParseSubBand(std::string_view name) {
  for (SubBand sub_band : kAllSubBands) {
    if (SubBandName(sub_band) == name) return sub_band;
  }
  return MakeError(ErrorCode::kParse, "unknown band '" + std::string(name) +
                                          "' (want one of 2g4, 5g-low, 5g-dfs, 5g-high, 6g)");
}

std::string_view BandFamilyName(BandFamily family) {
  switch (family) {
    case BandFamily::k2g4:
      return "2.4GHz";
    case BandFamily::k5g:
      return "5GHz";
    case BandFamily::k6g:
      return "6GHz";
  }
  return "?";
}

Result<BandFamily> ParseBandFamily(std::string_view name) {
  for (BandFamily family : {BandFamily::k2g4, BandFamily::k5g, BandFamily::k6g}) {
    if (name == BandFamilyName(family)) return family;
  }
  return MakeError(ErrorCode::kParse,
                   "'" + std::string(name) + "' is not a band family (want 2.4GHz, 5GHz or 6GHz)");
}

Result<void> CheckAssumedChannel(int freq_mhz, int bw_mhz) {
  if (!SubBandFromFrequency(freq_mhz)) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "freq_mhz " + std::to_string(freq_mhz) + " is not a Wi-Fi channel");
  }
  if (bw_mhz <= 0 || bw_mhz > 320) {
    return MakeError(ErrorCode::kInvalidArgument, "bw_mhz must be 1..320");
  }
  return Ok();
}

}  // namespace rttloc::core
