// MAC addresses (BSSIDs) and their organizationally unique identifiers (OUIs).
#ifndef RTTLOC_CORE_MAC_H_
#define RTTLOC_CORE_MAC_H_

#include <array>
#include <compare>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/result.h"

namespace rttloc::core {

// The high 24 bits of a MAC address: the vendor, which shares one-sided offsets (Horn 2022 sec. 8).
struct Oui {
  std::array<uint8_t, 3> bytes{};

  std::string ToString() const;  // "a0:b1:c2"
  auto operator<=>(const Oui&) const = default;
};

struct MacAddress {
  std::array<uint8_t, 6> bytes{};

  Oui oui() const { return Oui{{bytes[0], bytes[1], bytes[2]}}; }
  std::string ToString() const;  // "a0:b1:c2:00:00:01"
  std::string ToHex12() const;   // "a0b1c2000001", as in D-Bus object paths
  uint64_t ToU64() const;
  auto operator<=>(const MacAddress&) const = default;
};

// Accepts "aa:bb:cc:dd:ee:ff" (also '-' separated), case-insensitive; anything else is an error.
Result<MacAddress> ParseMac(std::string_view text);
// Accepts "aa:bb:cc".
Result<Oui> ParseOui(std::string_view text);

struct MacHash {
  size_t operator()(const MacAddress& mac) const { return std::hash<uint64_t>()(mac.ToU64()); }
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_MAC_H_
