// Netlink attributes over plain bytes: a writer that builds nested TLVs (struct nlattr layout,
// 4-byte aligned, zero padding) and a reader that checks every length before it reads. The codec
// builds and parses nl80211 and hwsim messages with these alone, so it is testable without a
// socket.
#ifndef RTTLOC_NL80211_ATTR_H_
#define RTTLOC_NL80211_ATTR_H_

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/mac.h"
#include "core/result.h"

namespace rttloc::nl80211 {

using Bytes = std::vector<uint8_t>;
using ByteView = std::span<const uint8_t>;

inline constexpr size_t kAttrHeaderSize = 4;
inline constexpr uint16_t kAttrTypeMask = 0x3fff;  // without NLA_F_NESTED / NLA_F_NET_BYTEORDER
inline constexpr uint16_t kAttrFlagNested = 0x8000;
constexpr size_t AlignTo4(size_t n) { return (n + 3) & ~size_t{3}; }

class AttrWriter {
 public:
  void PutFlag(uint16_t type) { Put(type, {}); }
  void PutU8(uint16_t type, uint8_t value) { PutScalar(type, value); }
  void PutU16(uint16_t type, uint16_t value) { PutScalar(type, value); }
  void PutU32(uint16_t type, uint32_t value) { PutScalar(type, value); }
  void PutS32(uint16_t type, int32_t value) { PutScalar(type, value); }
  void PutU64(uint16_t type, uint64_t value) { PutScalar(type, value); }
  void PutS64(uint16_t type, int64_t value) { PutScalar(type, value); }
  void PutMac(uint16_t type, const core::MacAddress& mac) { Put(type, mac.bytes); }
  void PutString(uint16_t type,
                 std::string_view text);  // NUL-terminated, as the kernel's NLA_STRING
  void Put(uint16_t type, ByteView payload);

  // BeginNested returns a handle for EndNested; nests may themselves nest.
  size_t BeginNested(uint16_t type);
  void EndNested(size_t handle);

  const Bytes& bytes() const { return bytes_; }
  Bytes Take() { return std::move(bytes_); }

 private:
  template <typename T>
  void PutScalar(uint16_t type, T value) {
    uint8_t raw[sizeof(T)];
    for (size_t i = 0; i < sizeof(T); ++i)
      raw[i] = static_cast<uint8_t>(static_cast<uint64_t>(value) >> (8 * i));
    Put(type, ByteView(raw, sizeof(T)));
  }
  Bytes bytes_;
};

// One attribute as found: its type (flags masked off) and payload.
struct RawAttr {
  uint16_t type = 0;
  ByteView payload;
};

// Splits a TLV stream into attributes. Truncated headers and lengths that run past the buffer are
// errors naming the offset; trailing padding shorter than a header is accepted.
core::Result<std::vector<RawAttr>> SplitAttrs(ByteView data, std::string_view where);

enum class AttrKind { kFlag, kU8, kU16, kU32, kU64, kS32, kS64, kMac, kString, kBinary, kNested };

struct AttrRule {
  uint16_t type = 0;
  AttrKind kind = AttrKind::kBinary;
  const char* name = "";
  bool required = false;
  bool repeated = false;  // may appear more than once (otherwise a duplicate is an error)
  size_t max_len = 0;     // for kBinary/kString/kNested: 0 = no limit
};

// A parsed attribute set: every known attribute checked against its rule (type, exact size for
// scalars, duplicates, required ones present). Unknown attribute types are ignored, as new kernels
// add them. Accessors are only valid for attributes that Has() reports; scalars read little-endian.
class AttrSet {
 public:
  static core::Result<AttrSet> Parse(ByteView data, std::span<const AttrRule> rules,
                                     std::string_view where);

  bool Has(uint16_t type) const;
  ByteView Bytes(uint16_t type) const;             // first occurrence
  std::vector<ByteView> All(uint16_t type) const;  // every occurrence of a repeated attribute
  uint8_t U8(uint16_t type) const;
  uint16_t U16(uint16_t type) const;
  uint32_t U32(uint16_t type) const;
  uint64_t U64(uint16_t type) const;
  int32_t S32(uint16_t type) const { return static_cast<int32_t>(U32(type)); }
  int64_t S64(uint16_t type) const { return static_cast<int64_t>(U64(type)); }
  core::MacAddress Mac(uint16_t type) const;
  std::string String(uint16_t type) const;  // without the terminating NUL

 private:
  std::vector<RawAttr> attrs_;
};

uint64_t ReadLe(ByteView bytes);  // little-endian unsigned value of up to 8 bytes

}  // namespace rttloc::nl80211

#endif  // RTTLOC_NL80211_ATTR_H_
