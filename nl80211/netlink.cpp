#include "nl80211/netlink.h"

#include <cstring>

namespace rttloc::nl80211 {
namespace {

using core::ErrorCode;
using core::MakeError;

constexpr size_t kNlHeaderSize = 16;
constexpr size_t kGenlHeaderSize = 4;
constexpr uint16_t kNlmsgNoop = 1;
constexpr uint16_t kNlmsgError = 2;
constexpr uint16_t kNlmsgDone = 3;
constexpr uint16_t kNlmsgOverrun = 4;
constexpr uint16_t kNlmsgerrAttrMsg = 1;
constexpr uint16_t kNlmsgerrAttrCookie = 3;

void PutLe(Bytes& out, size_t at, uint64_t value, size_t n) {
  for (size_t i = 0; i < n; ++i) out[at + i] = static_cast<uint8_t>(value >> (8 * i));
}

Bytes Header(uint32_t len, uint16_t type, uint16_t flags, uint32_t seq, uint32_t portid) {
  Bytes out(kNlHeaderSize, 0);
  PutLe(out, 0, len, 4);
  PutLe(out, 4, type, 2);
  PutLe(out, 6, flags, 2);
  PutLe(out, 8, seq, 4);
  PutLe(out, 12, portid, 4);
  return out;
}

Bytes EncodeGenl(uint16_t type, uint16_t flags, uint32_t seq, uint32_t portid,
                 const GenlMessage& message) {
  const size_t len = kNlHeaderSize + kGenlHeaderSize + message.attrs.size();
  Bytes out = Header(static_cast<uint32_t>(len), type, flags, seq, portid);
  out.push_back(message.cmd);
  out.push_back(1);  // genl version
  out.push_back(0);
  out.push_back(0);
  out.insert(out.end(), message.attrs.begin(), message.attrs.end());
  out.resize(AlignTo4(out.size()), 0);
  return out;
}

// The extended ACK TLVs after an nlmsgerr / done payload.
core::Result<void> ParseExtack(ByteView tlvs, NetlinkFrame& frame) {
  RTTLOC_ASSIGN_OR_RETURN(auto attrs, SplitAttrs(tlvs, "extended ACK"));
  for (const RawAttr& attr : attrs) {
    if (attr.type == kNlmsgerrAttrMsg) {
      std::string text(attr.payload.begin(), attr.payload.end());
      while (!text.empty() && text.back() == '\0') text.pop_back();
      frame.extack_msg = text;
    } else if (attr.type == kNlmsgerrAttrCookie) {
      if (attr.payload.size() != 8) {
        return MakeError(
            ErrorCode::kParse,
            "extended ACK: cookie with " + std::to_string(attr.payload.size()) + " bytes (want 8)");
      }
      frame.extack_cookie = ReadLe(attr.payload);
    }
  }
  return core::Ok();
}

}  // namespace

Bytes EncodeRequest(uint16_t family, uint16_t flags, uint32_t seq, uint32_t portid,
                    const GenlMessage& message) {
  return EncodeGenl(family, static_cast<uint16_t>(flags | kNlmFRequest), seq, portid, message);
}

Bytes EncodeData(uint16_t family, uint16_t flags, uint32_t seq, uint32_t portid,
                 const GenlMessage& message) {
  return EncodeGenl(family, flags, seq, portid, message);
}

Bytes EncodeError(uint32_t seq, uint32_t portid, int error, const std::string& extack_msg,
                  std::optional<uint64_t> cookie) {
  AttrWriter tlvs;
  if (!extack_msg.empty()) tlvs.PutString(kNlmsgerrAttrMsg, extack_msg);
  if (cookie) tlvs.PutU64(kNlmsgerrAttrCookie, *cookie);
  const bool has_tlvs = !tlvs.bytes().empty();
  const uint16_t flags = static_cast<uint16_t>(kNlmFCapped | (has_tlvs ? kNlmFAckTlvs : 0));
  const size_t len = kNlHeaderSize + 4 + kNlHeaderSize + tlvs.bytes().size();
  Bytes out = Header(static_cast<uint32_t>(len), kNlmsgError, flags, seq, portid);
  Bytes body(4 + kNlHeaderSize, 0);
  PutLe(body, 0, static_cast<uint32_t>(error), 4);
  PutLe(body, 4, kNlHeaderSize, 4);  // the echoed request header (capped: header only)
  PutLe(body, 12, seq, 4);
  out.insert(out.end(), body.begin(), body.end());
  out.insert(out.end(), tlvs.bytes().begin(), tlvs.bytes().end());
  return out;
}

Bytes EncodeDone(uint32_t seq, uint32_t portid, int error) {
  Bytes out = Header(kNlHeaderSize + 4, kNlmsgDone, kNlmFMulti, seq, portid);
  Bytes body(4, 0);
  PutLe(body, 0, static_cast<uint32_t>(error), 4);
  out.insert(out.end(), body.begin(), body.end());
  return out;
}

core::Result<std::vector<NetlinkFrame>> DecodeDatagram(ByteView datagram) {
  std::vector<NetlinkFrame> frames;
  size_t offset = 0;
  while (offset + kNlHeaderSize <= datagram.size()) {
    ByteView rest = datagram.subspan(offset);
    const size_t len = ReadLe(rest.subspan(0, 4));
    if (len < kNlHeaderSize || len > rest.size()) {
      return MakeError(ErrorCode::kParse, "netlink message at offset " + std::to_string(offset) +
                                              " has length " + std::to_string(len) + " (" +
                                              std::to_string(rest.size()) + " bytes left)");
    }
    NetlinkFrame frame;
    frame.type = static_cast<uint16_t>(ReadLe(rest.subspan(4, 2)));
    frame.flags = static_cast<uint16_t>(ReadLe(rest.subspan(6, 2)));
    frame.seq = static_cast<uint32_t>(ReadLe(rest.subspan(8, 4)));
    frame.portid = static_cast<uint32_t>(ReadLe(rest.subspan(12, 4)));
    ByteView body = rest.subspan(kNlHeaderSize, len - kNlHeaderSize);
    offset += AlignTo4(len);

    if (frame.type == kNlmsgNoop || frame.type == kNlmsgOverrun) continue;
    if (frame.type == kNlmsgError) {
      if (body.size() < 4 + kNlHeaderSize) {
        return MakeError(ErrorCode::kParse, "netlink error message too short (" +
                                                std::to_string(body.size()) + " bytes)");
      }
      frame.error = static_cast<int32_t>(ReadLe(body.subspan(0, 4)));
      frame.kind = frame.error == 0 ? NetlinkFrame::Kind::kAck : NetlinkFrame::Kind::kError;
      size_t tlv_at = 4 + kNlHeaderSize;
      if (!(frame.flags & kNlmFCapped)) {
        // The kernel echoed the whole request: skip its payload too.
        const size_t echoed = ReadLe(body.subspan(4, 4));
        tlv_at = 4 + AlignTo4(echoed);
      }
      if ((frame.flags & kNlmFAckTlvs) && tlv_at <= body.size()) {
        RTTLOC_RETURN_IF_ERROR(ParseExtack(body.subspan(tlv_at), frame));
      }
    } else if (frame.type == kNlmsgDone) {
      frame.kind = NetlinkFrame::Kind::kDone;
      if (body.size() >= 4) frame.error = static_cast<int32_t>(ReadLe(body.subspan(0, 4)));
      if ((frame.flags & kNlmFAckTlvs) && body.size() > 4) {
        RTTLOC_RETURN_IF_ERROR(ParseExtack(body.subspan(4), frame));
      }
    } else {
      if (body.size() < kGenlHeaderSize) {
        return MakeError(ErrorCode::kParse, "generic netlink message too short (" +
                                                std::to_string(body.size()) + " bytes)");
      }
      frame.kind = NetlinkFrame::Kind::kData;
      frame.message.cmd = body[0];
      frame.message.attrs.assign(body.begin() + kGenlHeaderSize, body.end());
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace rttloc::nl80211
