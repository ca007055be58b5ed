#include "daemon/nmea_feed.h"

#include <fcntl.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <vector>

#include <systemd/sd-daemon.h>
#include <systemd/sd-event.h>

#include "systemd/log.h"

namespace rttloc::daemon {

using core::ErrorCode;
using core::MakeError;
using core::Result;
using sd::Log;
using sd::LogLevel;

NmeaFeed::NmeaFeed(sd::EventLoop& loop, std::filesystem::path path)
    : loop_(loop), path_(std::move(path)) {}

Result<std::unique_ptr<NmeaFeed>> NmeaFeed::Create(sd::EventLoop& loop,
                                                   const std::filesystem::path& path) {
  const std::string name = path.string();
  if (!path.is_absolute()) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "NMEA socket " + name + ": want an absolute path");
  }
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  if (name.size() >= sizeof address.sun_path) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "NMEA socket " + name + ": longer than a Unix socket path may be (" +
                         std::to_string(sizeof address.sun_path - 1) + " bytes)");
  }
  std::memcpy(address.sun_path, name.c_str(), name.size() + 1);
  // A socket left by a crash is ours to replace; one that something listens on, or a file of
  // any other kind, is not.
  struct stat existing {};
  if (::lstat(name.c_str(), &existing) == 0) {
    if (!S_ISSOCK(existing.st_mode)) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "NMEA socket " + name + ": a file that is not a socket is there");
    }
    UniqueFd probe(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
    if (probe.get() >= 0 &&
        (::connect(probe.get(), reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0 ||
         errno == EAGAIN)) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "NMEA socket " + name + ": another process listens there");
    }
    if (::unlink(name.c_str()) != 0) return SysError("NMEA socket " + name + ": unlink", errno);
  }

  std::unique_ptr<NmeaFeed> feed(new NmeaFeed(loop, path));
  feed->listener_ = UniqueFd(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  const int fd = feed->listener_.get();
  if (fd < 0) return SysError("NMEA socket: socket", errno);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    return SysError("NMEA socket " + name + ": bind", errno);
  }
  struct stat bound {};
  if (::lstat(name.c_str(), &bound) == 0) {
    feed->device_ = bound.st_dev;
    feed->inode_ = bound.st_ino;
  }
  // Connecting takes write permission on the file: the position is for the owner and the group.
  if (::chmod(name.c_str(), 0660) != 0) return SysError("NMEA socket " + name + ": chmod", errno);
  if (::listen(fd, 8) != 0) return SysError("NMEA socket " + name + ": listen", errno);
  RTTLOC_RETURN_IF_ERROR(feed->Watch());
  return feed;
}

Result<std::unique_ptr<NmeaFeed>> NmeaFeed::Adopt(sd::EventLoop& loop, UniqueFd listener,
                                                  const std::string& name) {
  if (sd_is_socket_unix(listener.get(), SOCK_STREAM, 1, nullptr, 0) <= 0) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "NMEA socket " + name + ": not a listening Unix stream socket");
  }
  const int flags = ::fcntl(listener.get(), F_GETFL);
  if (flags < 0 || ::fcntl(listener.get(), F_SETFL, flags | O_NONBLOCK) != 0) {
    return SysError("NMEA socket " + name + ": fcntl", errno);
  }
  // Its path, for the Manager's NmeaSocket; `name` if it has none.
  sockaddr_un address{};
  socklen_t length = sizeof address;
  std::string path = name;
  if (::getsockname(listener.get(), reinterpret_cast<sockaddr*>(&address), &length) == 0 &&
      length > offsetof(sockaddr_un, sun_path) && address.sun_path[0] != '\0') {
    path.assign(address.sun_path, strnlen(address.sun_path, sizeof address.sun_path));
  }
  std::unique_ptr<NmeaFeed> feed(new NmeaFeed(loop, path));
  feed->listener_ = std::move(listener);
  feed->adopted_ = true;
  RTTLOC_RETURN_IF_ERROR(feed->Watch());
  return feed;
}

Result<void> NmeaFeed::Watch() {
  RTTLOC_ASSIGN_OR_RETURN(listener_watch_,
                          loop_.AddIo(listener_.get(), EPOLLIN, [this](uint32_t) { Accept(); }));
  return core::Ok();
}

NmeaFeed::~NmeaFeed() {
  clients_.clear();
  dropped_.clear();
  listener_watch_ = sd::IoWatch();
  struct stat now {};
  if (inode_ != 0 && ::lstat(path_.c_str(), &now) == 0 && now.st_dev == device_ &&
      now.st_ino == inode_) {
    ::unlink(path_.c_str());
  }
}

void NmeaFeed::Accept() {
  dropped_.clear();
  for (;;) {
    UniqueFd fd(::accept4(listener_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (fd.get() < 0) {
      const int error = errno;
      if (error == EINTR || error == ECONNABORTED) continue;
      if (error == EAGAIN || error == EWOULDBLOCK) return;
      // Out of descriptors or memory the connection stays pending, and a level-triggered watch
      // would call again at once: the listener rests until the next fix.
      Log(LogLevel::kWarning, "NMEA socket %s: accept: %s; not accepting until the next fix",
          path_.c_str(), std::strerror(error));
      (void)sd_event_source_set_enabled(listener_watch_.get(), SD_EVENT_OFF);
      listener_resting_ = true;
      return;
    }
    if (clients_.size() >= kMostNmeaClients) {
      Log(LogLevel::kWarning, "NMEA socket %s: %zu clients already, one more refused",
          path_.c_str(), clients_.size());
      continue;  // closes it
    }
    clients_.push_back(Client{std::move(fd), {}});
    auto client = std::prev(clients_.end());
    const int client_fd = client->fd.get();
    // Clients have nothing to say: what they send is read and dropped, and the end of it (or an
    // error) ends the client.
    Result<sd::IoWatch> watch = loop_.AddIo(client_fd, EPOLLIN, [this, client](uint32_t) {
      char discard[512];
      for (;;) {
        const ssize_t n = ::recv(client->fd.get(), discard, sizeof discard, MSG_DONTWAIT);
        if (n > 0) continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
        if (n < 0 && errno == EINTR) continue;
        Drop(client, n == 0 ? "closed" : std::strerror(errno));
        return;
      }
    });
    if (!watch) {
      Log(LogLevel::kWarning, "NMEA socket %s: %s", path_.c_str(),
          watch.error().ToString().c_str());
      clients_.erase(client);
      continue;
    }
    client->watch = std::move(*watch);
    Log(LogLevel::kDebug, "NMEA socket %s: a client connected (%zu now)", path_.c_str(),
        clients_.size());
  }
}

void NmeaFeed::Drop(std::list<Client>::iterator client, const char* why) {
  // Its watch may be the one whose callback runs now: it is switched off here and destroyed,
  // with the connection, at the next Accept or Publish.
  (void)sd_event_source_set_enabled(client->watch.get(), SD_EVENT_OFF);
  dropped_.splice(dropped_.end(), clients_, client);
  Log(LogLevel::kDebug, "NMEA socket %s: a client left (%s; %zu now)", path_.c_str(), why,
      clients_.size());
}

void NmeaFeed::Publish(const NmeaFix& fix) {
  dropped_.clear();
  if (listener_resting_) {
    listener_resting_ = false;
    (void)sd_event_source_set_enabled(listener_watch_.get(), SD_EVENT_ON);
  }
  if (clients_.empty()) return;
  const std::string sentences = FormatNmeaEpoch(fix);
  for (auto client = clients_.begin(); client != clients_.end();) {
    const auto next = std::next(client);
    const ssize_t n =
        ::send(client->fd.get(), sentences.data(), sentences.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    // Half an epoch would break the next one's framing: a client that cannot take it all goes.
    if (n != static_cast<ssize_t>(sentences.size())) {
      Drop(client, n < 0 ? std::strerror(errno) : "not reading");
    }
    client = next;
  }
}

}  // namespace rttloc::daemon
