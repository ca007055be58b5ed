#include "nl80211/attr.h"

#include <algorithm>
#include <cstring>
#include <optional>

namespace rttloc::nl80211 {
namespace {

using core::ErrorCode;
using core::MakeError;

size_t FixedSize(AttrKind kind) {
  switch (kind) {
    case AttrKind::kFlag:
      return 0;
    case AttrKind::kU8:
      return 1;
    case AttrKind::kU16:
      return 2;
    case AttrKind::kU32:
    case AttrKind::kS32:
      return 4;
    case AttrKind::kU64:
    case AttrKind::kS64:
      return 8;
    case AttrKind::kMac:
      return 6;
    case AttrKind::kString:
    case AttrKind::kBinary:
    case AttrKind::kNested:
      return SIZE_MAX;
  }
  return SIZE_MAX;
}

const char* KindName(AttrKind kind) {
  switch (kind) {
    case AttrKind::kFlag:
      return "flag";
    case AttrKind::kU8:
      return "u8";
    case AttrKind::kU16:
      return "u16";
    case AttrKind::kU32:
      return "u32";
    case AttrKind::kU64:
      return "u64";
    case AttrKind::kS32:
      return "s32";
    case AttrKind::kS64:
      return "s64";
    case AttrKind::kMac:
      return "MAC address";
    case AttrKind::kString:
      return "string";
    case AttrKind::kBinary:
      return "binary";
    case AttrKind::kNested:
      return "nest";
  }
  return "?";
}

}  // namespace

void AttrWriter::PutString(uint16_t type, std::string_view text) {
  Bytes raw(text.begin(), text.end());
  raw.push_back(0);
  Put(type, raw);
}

void AttrWriter::Put(uint16_t type, ByteView payload) {
  const size_t len = kAttrHeaderSize + payload.size();
  const size_t start = bytes_.size();
  bytes_.resize(start + AlignTo4(len), 0);
  bytes_[start] = static_cast<uint8_t>(len & 0xff);
  bytes_[start + 1] = static_cast<uint8_t>(len >> 8);
  bytes_[start + 2] = static_cast<uint8_t>(type & 0xff);
  bytes_[start + 3] = static_cast<uint8_t>(type >> 8);
  if (!payload.empty())
    std::memcpy(bytes_.data() + start + kAttrHeaderSize, payload.data(), payload.size());
}

size_t AttrWriter::BeginNested(uint16_t type) {
  const size_t start = bytes_.size();
  Put(static_cast<uint16_t>(type | kAttrFlagNested), {});
  return start;
}

void AttrWriter::EndNested(size_t handle) {
  const size_t len = bytes_.size() - handle;
  bytes_[handle] = static_cast<uint8_t>(len & 0xff);
  bytes_[handle + 1] = static_cast<uint8_t>(len >> 8);
}

uint64_t ReadLe(ByteView bytes) {
  uint64_t value = 0;
  for (size_t i = 0; i < bytes.size() && i < 8; ++i)
    value |= static_cast<uint64_t>(bytes[i]) << (8 * i);
  return value;
}

core::Result<std::vector<RawAttr>> SplitAttrs(ByteView data, std::string_view where) {
  std::vector<RawAttr> attrs;
  size_t offset = 0;
  while (offset < data.size()) {
    const size_t left = data.size() - offset;
    if (left < kAttrHeaderSize) {
      // Only zero padding may trail the last attribute.
      if (std::all_of(data.begin() + offset, data.end(), [](uint8_t b) { return b == 0; })) break;
      return MakeError(
          ErrorCode::kParse,
          std::string(where) + ": truncated attribute header at offset " + std::to_string(offset));
    }
    const size_t len = ReadLe(data.subspan(offset, 2));
    const uint16_t type =
        static_cast<uint16_t>(ReadLe(data.subspan(offset + 2, 2)) & kAttrTypeMask);
    if (len < kAttrHeaderSize) {
      return MakeError(ErrorCode::kParse, std::string(where) + ": attribute " +
                                              std::to_string(type) + " at offset " +
                                              std::to_string(offset) + " has length " +
                                              std::to_string(len) + " (< 4)");
    }
    if (len > left) {
      return MakeError(ErrorCode::kParse,
                       std::string(where) + ": attribute " + std::to_string(type) + " at offset " +
                           std::to_string(offset) + " is truncated (length " + std::to_string(len) +
                           ", " + std::to_string(left) + " bytes left)");
    }
    attrs.push_back({type, data.subspan(offset + kAttrHeaderSize, len - kAttrHeaderSize)});
    offset += std::min(AlignTo4(len), left);
  }
  return attrs;
}

core::Result<AttrSet> AttrSet::Parse(ByteView data, std::span<const AttrRule> rules,
                                     std::string_view where) {
  RTTLOC_ASSIGN_OR_RETURN(auto attrs, SplitAttrs(data, where));
  AttrSet set;
  std::vector<int> seen(rules.size(), 0);
  for (const RawAttr& attr : attrs) {
    auto rule = std::find_if(rules.begin(), rules.end(),
                             [&](const AttrRule& r) { return r.type == attr.type; });
    if (rule == rules.end()) continue;  // unknown to us: newer kernels add attributes
    const size_t index = static_cast<size_t>(rule - rules.begin());
    const std::string name = std::string(where) + ": " + rule->name;
    if (++seen[index] > 1 && !rule->repeated) {
      return MakeError(ErrorCode::kParse, name + ": duplicate attribute");
    }
    const size_t want = FixedSize(rule->kind);
    const size_t got = attr.payload.size();
    if (want != SIZE_MAX && got != want) {
      return MakeError(ErrorCode::kParse, name + ": " + KindName(rule->kind) + " with " +
                                              std::to_string(got) + " bytes (want " +
                                              std::to_string(want) + ")");
    }
    if (rule->max_len != 0 && got > rule->max_len) {
      return MakeError(ErrorCode::kParse, name + ": " + std::to_string(got) + " bytes (at most " +
                                              std::to_string(rule->max_len) + ")");
    }
    if (rule->kind == AttrKind::kString && (got == 0 || attr.payload[got - 1] != 0)) {
      return MakeError(ErrorCode::kParse, name + ": string without a terminating NUL");
    }
    if (rule->kind == AttrKind::kNested) {
      RTTLOC_RETURN_IF_ERROR(SplitAttrs(attr.payload, name));
    }
    set.attrs_.push_back(attr);
  }
  for (size_t i = 0; i < rules.size(); ++i) {
    if (rules[i].required && seen[i] == 0) {
      return MakeError(ErrorCode::kParse,
                       std::string(where) + ": missing attribute " + rules[i].name);
    }
  }
  return set;
}

bool AttrSet::Has(uint16_t type) const {
  return std::any_of(attrs_.begin(), attrs_.end(),
                     [&](const RawAttr& a) { return a.type == type; });
}

ByteView AttrSet::Bytes(uint16_t type) const {
  for (const RawAttr& attr : attrs_) {
    if (attr.type == type) return attr.payload;
  }
  return {};
}

std::vector<ByteView> AttrSet::All(uint16_t type) const {
  std::vector<ByteView> out;
  for (const RawAttr& attr : attrs_) {
    if (attr.type == type) out.push_back(attr.payload);
  }
  return out;
}

uint8_t AttrSet::U8(uint16_t type) const { return static_cast<uint8_t>(ReadLe(Bytes(type))); }
uint16_t AttrSet::U16(uint16_t type) const { return static_cast<uint16_t>(ReadLe(Bytes(type))); }
uint32_t AttrSet::U32(uint16_t type) const { return static_cast<uint32_t>(ReadLe(Bytes(type))); }
uint64_t AttrSet::U64(uint16_t type) const { return ReadLe(Bytes(type)); }

core::MacAddress AttrSet::Mac(uint16_t type) const {
  core::MacAddress mac;
  ByteView raw = Bytes(type);
  if (raw.size() == mac.bytes.size()) std::copy(raw.begin(), raw.end(), mac.bytes.begin());
  return mac;
}

std::string AttrSet::String(uint16_t type) const {
  ByteView raw = Bytes(type);
  std::string text(raw.begin(), raw.end());
  while (!text.empty() && text.back() == '\0') text.pop_back();
  return text;
}

}  // namespace rttloc::nl80211
