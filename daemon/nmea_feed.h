// The NMEA feed (DESIGN.md sec. 1, "NMEA socket"): a listening Unix stream socket, for GeoClue's
// NMEA source ([network-nmea] nmea-socket=) and anything else that reads NMEA 0183. Every
// accepted client gets each fix's sentences (daemon/nmea.h) in one write; a client that does not
// take them at once (its buffer full, or gone) is dropped rather than waited for. Passive: the
// loop calls it.
#ifndef RTTLOC_DAEMON_NMEA_FEED_H_
#define RTTLOC_DAEMON_NMEA_FEED_H_

#include <sys/types.h>

#include <filesystem>
#include <list>
#include <memory>
#include <string>

#include "core/result.h"
#include "daemon/nmea.h"
#include "daemon/posix.h"
#include "systemd/event_loop.h"

namespace rttloc::daemon {

// At most this many clients at once; a further one is closed at once.
inline constexpr size_t kMostNmeaClients = 16;

class NmeaFeed {
 public:
  // Listens on `path` (absolute; its folder must exist), mode 0660 in rttlocd's group. A socket
  // left at `path` by a crash is replaced; one that another process listens on, or any other
  // file there, is an error. (Giving the socket
  // to another group takes chown, which rttlocd.service's system call filter forbids: that is
  // what rttlocd-nmea.socket and Adopt are for.)
  static core::Result<std::unique_ptr<NmeaFeed>> Create(sd::EventLoop& loop,
                                                        const std::filesystem::path& path);
  // Serves on a listening Unix stream socket made by someone else (systemd's
  // rttlocd-nmea.socket, passed as "nmea"), which it owns from now on but whose file it leaves.
  // Its path() is the socket's, or `name` for one without a path.
  static core::Result<std::unique_ptr<NmeaFeed>> Adopt(sd::EventLoop& loop, UniqueFd listener,
                                                       const std::string& name);
  ~NmeaFeed();  // closes the clients and removes the socket file
  NmeaFeed(const NmeaFeed&) = delete;
  NmeaFeed& operator=(const NmeaFeed&) = delete;

  // Writes the fix to every client.
  void Publish(const NmeaFix& fix);
  size_t clients() const { return clients_.size(); }
  const std::filesystem::path& path() const { return path_; }
  bool adopted() const { return adopted_; }

 private:
  struct Client {
    UniqueFd fd;
    sd::IoWatch watch;  // destroyed before the fd is closed
  };
  NmeaFeed(sd::EventLoop& loop, std::filesystem::path path);
  core::Result<void> Watch();
  void Accept();
  void Drop(std::list<Client>::iterator client, const char* why);

  sd::EventLoop& loop_;
  std::filesystem::path path_;
  UniqueFd listener_;
  sd::IoWatch listener_watch_;
  std::list<Client> clients_;
  std::list<Client> dropped_;  // until their watches are surely not running
  bool adopted_ = false;
  bool listener_resting_ = false;  // accept ran out of descriptors: off until the next Publish
  dev_t device_ = 0;  // of the socket file, so that the destructor removes only its own
  ino_t inode_ = 0;
};

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_NMEA_FEED_H_
