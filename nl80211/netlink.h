// Netlink framing over plain bytes: encodes a generic-netlink request (nlmsghdr + genlmsghdr +
// attributes) and decodes what a netlink socket returns (data messages, ACKs and errors with their
// extended-ACK text and cookie, end of dump). The transport moves these bytes; nothing here does
// I/O.
#ifndef RTTLOC_NL80211_NETLINK_H_
#define RTTLOC_NL80211_NETLINK_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/result.h"
#include "nl80211/attr.h"

namespace rttloc::nl80211 {

// A generic-netlink message body: command and attributes (after the genlmsghdr).
struct GenlMessage {
  uint8_t cmd = 0;
  Bytes attrs;
};

inline constexpr uint16_t kNlmFRequest = 0x1;
inline constexpr uint16_t kNlmFMulti = 0x2;
inline constexpr uint16_t kNlmFAck = 0x4;
inline constexpr uint16_t kNlmFDump = 0x300;
inline constexpr uint16_t kNlmFCapped = 0x100;   // on NLMSG_ERROR: the request is not echoed
inline constexpr uint16_t kNlmFAckTlvs = 0x200;  // on NLMSG_ERROR / DONE: extended ACK follows

struct NetlinkFrame {
  enum class Kind { kData, kAck, kError, kDone };
  Kind kind = Kind::kData;
  uint16_t type = 0;  // nlmsg_type (the family id for data)
  uint16_t flags = 0;
  uint32_t seq = 0;
  uint32_t portid = 0;
  GenlMessage message;                    // kData
  int error = 0;                          // kError / kDone: a negative errno (0 for kAck)
  std::string extack_msg;                 // NLMSGERR_ATTR_MSG, if the kernel gave one
  std::optional<uint64_t> extack_cookie;  // NLMSGERR_ATTR_COOKIE (PEER_MEASUREMENT_START's cookie)
};

Bytes EncodeRequest(uint16_t family, uint16_t flags, uint32_t seq, uint32_t portid,
                    const GenlMessage& message);

// Decodes one datagram (several netlink messages may share it). A frame whose header lies about
// its length is an error; so is a data message too short for its genlmsghdr.
core::Result<std::vector<NetlinkFrame>> DecodeDatagram(ByteView datagram);

// Test and medium helpers: encode what the kernel would send.
Bytes EncodeData(uint16_t family, uint16_t flags, uint32_t seq, uint32_t portid,
                 const GenlMessage& message);
Bytes EncodeError(uint32_t seq, uint32_t portid, int error, const std::string& extack_msg = {},
                  std::optional<uint64_t> cookie = std::nullopt);
Bytes EncodeDone(uint32_t seq, uint32_t portid, int error = 0);

}  // namespace rttloc::nl80211

#endif  // RTTLOC_NL80211_NETLINK_H_
