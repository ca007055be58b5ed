// libnl-genl-3 sockets for the transport. libnl only creates, connects and configures the sockets
// and resolves names; messages are framed by nl80211/netlink.h and moved with send/recv.
#include <errno.h>
#include <linux/ethtool.h>
#include <linux/netlink.h>
#include <linux/nl80211.h>
#include <linux/sockios.h>
#include <net/if.h>
#include <netlink/genl/ctrl.h>
#include <netlink/genl/genl.h>
#include <netlink/netlink.h>
#include <netlink/socket.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "nl80211/codec.h"
#include "nl80211/transport.h"

#ifndef SOL_NETLINK
#define SOL_NETLINK 270
#endif

namespace rttloc::nl80211 {
namespace {

using core::ErrorCode;
using core::MakeError;

struct NlSockDeleter {
  void operator()(nl_sock* sk) const { nl_socket_free(sk); }
};
using NlSockPtr = std::unique_ptr<nl_sock, NlSockDeleter>;

core::Error LibnlError(const std::string& what, int nle) {
  return MakeError(ErrorCode::kIo, what + ": " + nl_geterror(nle), 0);
}

core::Result<NlSockPtr> Connect() {
  NlSockPtr sk(nl_socket_alloc());
  if (!sk) return MakeError(ErrorCode::kIo, "nl_socket_alloc failed", ENOMEM);
  if (int err = genl_connect(sk.get()); err < 0) return LibnlError("genl_connect", err);
  return sk;
}

class NetlinkChannel final : public Channel {
 public:
  NetlinkChannel(NlSockPtr sk, uint16_t family) : sk_(std::move(sk)), family_(family) {}

  int Fd() const override { return nl_socket_get_fd(sk_.get()); }

  core::Result<uint32_t> Send(const GenlMessage& message, uint16_t flags) override {
    const uint32_t seq = next_seq_++;
    const Bytes datagram = EncodeRequest(family_, flags, seq, 0, message);
    const ssize_t sent = ::send(Fd(), datagram.data(), datagram.size(), MSG_DONTWAIT);
    if (sent < 0) {
      const int err = errno;
      return MakeError(err == EAGAIN ? ErrorCode::kBusy : ErrorCode::kIo,
                       std::string("send ") + CommandName(message.cmd) + ": " + std::strerror(err),
                       err);
    }
    return seq;
  }

  core::Result<std::vector<NetlinkFrame>> Receive() override {
    std::vector<NetlinkFrame> frames;
    for (;;) {
      const ssize_t got = ::recv(Fd(), buffer_.data(), buffer_.size(), MSG_DONTWAIT);
      if (got < 0) {
        const int err = errno;
        if (err == EAGAIN || err == EINTR) break;
        if (err == ENOBUFS) {
          if (!frames.empty()) break;  // hand these over; the overrun is reported on the next call
          return MakeError(ErrorCode::kIo, "netlink receive buffer overrun: events lost", ENOBUFS);
        }
        return MakeError(ErrorCode::kIo, std::string("netlink recv: ") + std::strerror(err), err);
      }
      if (got == 0) break;
      auto decoded = DecodeDatagram(ByteView(buffer_.data(), static_cast<size_t>(got)));
      if (!decoded) return decoded.error();
      for (NetlinkFrame& frame : *decoded) frames.push_back(std::move(frame));
    }
    return frames;
  }

 private:
  NlSockPtr sk_;
  uint16_t family_;
  uint32_t next_seq_ = 1;
  Bytes buffer_ = Bytes(256 * 1024);
};

class NetlinkChannelFactory final : public ChannelFactory {
 public:
  core::Result<std::unique_ptr<Channel>> Open(ChannelKind kind) override {
    RTTLOC_ASSIGN_OR_RETURN(NlSockPtr sk, Connect());
    if (!family_) {
      const int family = genl_ctrl_resolve(sk.get(), NL80211_GENL_NAME);
      if (family < 0) {
        return MakeError(
            ErrorCode::kUnsupported,
            std::string("generic netlink family nl80211 not found (is cfg80211 loaded?): ") +
                nl_geterror(family));
      }
      family_ = static_cast<uint16_t>(family);
      for (const char* group : {NL80211_MULTICAST_GROUP_SCAN, NL80211_MULTICAST_GROUP_CONFIG,
                                NL80211_MULTICAST_GROUP_MLME}) {
        const int id = genl_ctrl_resolve_grp(sk.get(), NL80211_GENL_NAME, group);
        if (id >= 0) groups_.push_back(id);
      }
    }
    const int one = 1;
    // Errors to carry the kernel's extack text (and PEER_MEASUREMENT_START's cookie), without
    // echoing the request back.
    setsockopt(nl_socket_get_fd(sk.get()), SOL_NETLINK, NETLINK_EXT_ACK, &one, sizeof(one));
    setsockopt(nl_socket_get_fd(sk.get()), SOL_NETLINK, NETLINK_CAP_ACK, &one, sizeof(one));
    if (kind == ChannelKind::kEvents) {
      for (int group : groups_) {
        if (int err = nl_socket_add_membership(sk.get(), group); err < 0) {
          return LibnlError("join nl80211 multicast group", err);
        }
      }
    }
    // Dumps (split wiphy messages are several KiB each), events and PMSR results all need room.
    nl_socket_set_buffer_size(sk.get(), 1 << 20, 0);
    if (int err = nl_socket_set_nonblocking(sk.get()); err < 0)
      return LibnlError("set non-blocking", err);
    return std::unique_ptr<Channel>(std::make_unique<NetlinkChannel>(std::move(sk), *family_));
  }

  core::Result<DriverInfo> ReadDriverInfo(const std::string& name) override {
    if (name.empty() || name.size() >= IFNAMSIZ) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "bad interface name '" + EscapeText(name) + "'");
    }
    // Any socket carries the ioctl to the device; a netlink one is what the unit's
    // RestrictAddressFamilies allows (ethtool itself falls back to it).
    const int fd = socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_GENERIC);
    if (fd < 0) return MakeError(ErrorCode::kIo, "socket: " + std::string(strerror(errno)), errno);
    ethtool_drvinfo info{};
    info.cmd = ETHTOOL_GDRVINFO;
    ifreq request{};
    std::memcpy(request.ifr_name, name.data(), name.size());
    request.ifr_data = reinterpret_cast<char*>(&info);
    const int result = ioctl(fd, SIOCETHTOOL, &request);
    const int saved_errno = errno;
    close(fd);
    if (result < 0) {
      return MakeError(
          ErrorCode::kIo,
          "ETHTOOL_GDRVINFO on " + EscapeText(name) + ": " + std::string(strerror(saved_errno)),
          saved_errno);
    }
    return DriverInfo{
        std::string(info.driver, strnlen(info.driver, sizeof info.driver)),
        std::string(info.fw_version, strnlen(info.fw_version, sizeof info.fw_version))};
  }

 private:
  std::optional<uint16_t> family_;
  std::vector<int> groups_;
};

}  // namespace

std::unique_ptr<ChannelFactory> MakeNetlinkChannelFactory() {
  return std::make_unique<NetlinkChannelFactory>();
}

}  // namespace rttloc::nl80211
