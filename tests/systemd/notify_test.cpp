#include "systemd/notify.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

namespace rttloc::sd {
namespace {

// A datagram socket standing in for the service manager's $NOTIFY_SOCKET.
class NotifySocket {
 public:
  NotifySocket() : path_("/tmp/rttloc-notify-" + std::to_string(getpid()) + ".sock") {
    unlink(path_.c_str());
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path_.c_str());
    bound_ = bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
    setenv("NOTIFY_SOCKET", path_.c_str(), 1);
  }
  ~NotifySocket() {
    unsetenv("NOTIFY_SOCKET");
    close(fd_);
    unlink(path_.c_str());
  }
  bool bound() const { return bound_; }
  std::string Receive() {
    char buffer[1024];
    const ssize_t n = recv(fd_, buffer, sizeof(buffer), MSG_DONTWAIT);
    return n > 0 ? std::string(buffer, static_cast<size_t>(n)) : std::string();
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool bound_ = false;
};

TEST(NotifyTest, ReadySendsReadyAndStatusInOneMessage) {
  NotifySocket manager;
  ASSERT_TRUE(manager.bound());
  EXPECT_TRUE(NotifyReady("ranging 7 APs, fix +-2.1 m"));
  EXPECT_EQ(manager.Receive(), "READY=1\nSTATUS=ranging 7 APs, fix +-2.1 m");
}

TEST(NotifyTest, StatusIsCutToOneLine) {
  NotifySocket manager;
  ASSERT_TRUE(manager.bound());
  EXPECT_TRUE(NotifyStatus("first line\nREADY=1"));
  EXPECT_EQ(manager.Receive(), "STATUS=first line");
}

TEST(NotifyTest, StoppingAndReloading) {
  NotifySocket manager;
  ASSERT_TRUE(manager.bound());
  EXPECT_TRUE(NotifyStopping("stopping"));
  EXPECT_EQ(manager.Receive(), "STOPPING=1\nSTATUS=stopping");
  EXPECT_TRUE(NotifyReloading("reloading"));
  const std::string reloading = manager.Receive();
  EXPECT_EQ(reloading.rfind("RELOADING=1\nMONOTONIC_USEC=", 0), 0u) << reloading;
  EXPECT_NE(reloading.find("\nSTATUS=reloading"), std::string::npos) << reloading;
}

TEST(NotifyTest, WithoutAServiceManagerNothingIsSent) {
  unsetenv("NOTIFY_SOCKET");
  EXPECT_FALSE(NotifyReady("x"));
  EXPECT_FALSE(NotifyStatus("x"));
}

}  // namespace
}  // namespace rttloc::sd
