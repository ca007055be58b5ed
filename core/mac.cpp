#include "core/mac.h"

#include <cstdio>

namespace rttloc::core {
namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Parses `count` hex octets separated by ':' or '-' (one separator style throughout).
template <size_t kCount>
Result<std::array<uint8_t, kCount>> ParseOctets(std::string_view text, const char* what) {
  std::array<uint8_t, kCount> out{};
  const size_t expected_length = kCount * 3 - 1;
  auto bad = [&]() {
    return MakeError(ErrorCode::kParse,
                     std::string("'") + std::string(text) + "' is not a valid " + what);
  };
  if (text.size() != expected_length) return bad();
  const char separator = kCount > 1 ? text[2] : ':';
  if (separator != ':' && separator != '-') return bad();
  for (size_t i = 0; i < kCount; ++i) {
    const int hi = HexValue(text[i * 3]);
    const int lo = HexValue(text[i * 3 + 1]);
    if (hi < 0 || lo < 0) return bad();
    if (i + 1 < kCount && text[i * 3 + 2] != separator) return bad();
    out[i] = static_cast<uint8_t>(hi * 16 + lo);
  }
  return out;
}

}  // namespace

std::string Oui::ToString() const {
  char buffer[9];
  std::snprintf(buffer, sizeof(buffer), "%02x:%02x:%02x", bytes[0], bytes[1], bytes[2]);
  return buffer;
}

std::string MacAddress::ToString() const {
  char buffer[18];
  std::snprintf(buffer, sizeof(buffer), "%02x:%02x:%02x:%02x:%02x:%02x", bytes[0], bytes[1],
                bytes[2], bytes[3], bytes[4], bytes[5]);
  return buffer;
}

std::string MacAddress::ToHex12() const {
  char buffer[13];
  std::snprintf(buffer, sizeof(buffer), "%02x%02x%02x%02x%02x%02x", bytes[0], bytes[1], bytes[2],
                bytes[3], bytes[4], bytes[5]);
  return buffer;
}

uint64_t MacAddress::ToU64() const {
  uint64_t value = 0;
  for (uint8_t b : bytes) value = (value << 8) | b;
  return value;
}

Result<MacAddress> ParseMac(std::string_view text) {
  auto octets = ParseOctets<6>(text, "MAC address (want aa:bb:cc:dd:ee:ff)");
  if (!octets) return octets.error();
  return MacAddress{*octets};
}

Result<Oui> ParseOui(std::string_view text) {
  auto octets = ParseOctets<3>(text, "OUI (want aa:bb:cc)");
  if (!octets) return octets.error();
  return Oui{*octets};
}

}  // namespace rttloc::core
