// The transport: netlink sockets that speak nl80211, behind a small interface so the backend can
// be driven by a fake kernel in tests. A Channel is one socket; the backend opens one for requests
// and dumps, one for multicast events, and a new one for every measurement session (the kernel
// unicasts PMSR results to the requesting socket only, and closing it aborts the measurement).
#ifndef RTTLOC_NL80211_TRANSPORT_H_
#define RTTLOC_NL80211_TRANSPORT_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.h"
#include "nl80211/netlink.h"

namespace rttloc::nl80211 {

class Channel {
 public:
  virtual ~Channel() = default;
  // A pollable descriptor, or -1 (fakes): the host then just calls Receive.
  virtual int Fd() const = 0;
  // Sends a request with NLM_F_REQUEST | `flags`; returns its sequence number. Never blocks.
  virtual core::Result<uint32_t> Send(const GenlMessage& message, uint16_t flags) = 0;
  // Everything readable now, without blocking (empty when nothing is pending). A receive-buffer
  // overrun is an error with sys_errno ENOBUFS: multicast events were lost.
  virtual core::Result<std::vector<NetlinkFrame>> Receive() = 0;
};

// What ETHTOOL_GDRVINFO says of an interface (cfg80211 answers it for every Wi-Fi netdev).
struct DriverInfo {
  std::string driver;    // "iwlwifi"
  std::string firmware;  // "72.daa05125.0 ty-a0-gf-a0-72.uc", or "N/A"
};

enum class ChannelKind {
  kRequests,     // commands and dumps
  kEvents,       // joined to the "scan", "config" and "mlme" groups
  kMeasurement,  // one PEER_MEASUREMENT_START session
};

class ChannelFactory {
 public:
  virtual ~ChannelFactory() = default;
  virtual core::Result<std::unique_ptr<Channel>> Open(ChannelKind kind) = 0;
  // The driver and firmware of interface `name`.
  virtual core::Result<DriverInfo> ReadDriverInfo(const std::string& name) = 0;
};

// libnl-backed sockets: non-blocking, NETLINK_EXT_ACK and NETLINK_CAP_ACK on, family and groups
// resolved by name once, a large receive buffer for events and measurements.
std::unique_ptr<ChannelFactory> MakeNetlinkChannelFactory();

}  // namespace rttloc::nl80211

#endif  // RTTLOC_NL80211_TRANSPORT_H_
