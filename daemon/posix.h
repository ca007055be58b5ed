// What the daemon's system-call code shares: a descriptor closed on every path out, and errno as
// an error value.
#ifndef RTTLOC_DAEMON_POSIX_H_
#define RTTLOC_DAEMON_POSIX_H_

#include <unistd.h>

#include <cstring>
#include <string>
#include <utility>

#include "core/result.h"

namespace rttloc::daemon {

// "what: strerror(error)", keeping the errno.
inline core::Error SysError(const std::string& what, int error) {
  return core::MakeError(core::ErrorCode::kIo, what + ": " + std::strerror(error), error);
}

class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() {
    if (fd_ >= 0) ::close(fd_);
  }
  UniqueFd(UniqueFd&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept {
    if (this != &other) {
      if (fd_ >= 0) ::close(fd_);
      fd_ = std::exchange(other.fd_, -1);
    }
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  int get() const { return fd_; }
  // Closing can report a deferred write error (NFS, quotas): it is part of a write.
  int Close() { return ::close(std::exchange(fd_, -1)); }

 private:
  int fd_ = -1;
};

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_POSIX_H_
