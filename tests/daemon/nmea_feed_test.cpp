#include "daemon/nmea_feed.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <fstream>

#include "tests/core/temp_dir.h"

namespace rttloc::daemon {
namespace {

namespace fs = std::filesystem;

NmeaFix SomeFix(double latitude_deg) {
  NmeaFix fix;
  fix.utc_usec = 1798108245'120000;
  fix.latitude_deg = latitude_deg;
  fix.longitude_deg = -71.0948269;
  fix.accuracy_m = 2.0;
  fix.used_aps = 5;
  return fix;
}

sockaddr_un AddressOf(const fs::path& path) {
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, path.c_str(), sizeof address.sun_path - 1);
  return address;
}

// A Unix stream socket bound at `path`, not listening.
UniqueFd Bound(const fs::path& path) {
  UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  const sockaddr_un address = AddressOf(path);
  EXPECT_EQ(::bind(fd.get(), reinterpret_cast<const sockaddr*>(&address), sizeof address), 0)
      << std::strerror(errno);
  return fd;
}

class NmeaFeedTest : public ::testing::Test {
 protected:
  void SetUp() override { loop_ = std::move(sd::EventLoop::Create().value()); }

  // A connected client (blocking reads with a timeout, so a test cannot hang).
  UniqueFd Connect() const {
    UniqueFd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    const sockaddr_un address = AddressOf(path_);
    EXPECT_EQ(::connect(fd.get(), reinterpret_cast<const sockaddr*>(&address), sizeof address), 0)
        << std::strerror(errno);
    timeval timeout{5, 0};
    ::setsockopt(fd.get(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    return fd;
  }
  void Spin() {
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(loop_->RunOnce(10'000).has_value());
  }
  static std::string ReadSome(int fd, size_t want) {
    std::string text;
    char buffer[4096];
    while (text.size() < want) {
      const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      text.append(buffer, static_cast<size_t>(n));
    }
    return text;
  }

  test::TempDir temp_{"rttloc-nmea-"};
  const fs::path path_ = temp_.path() / "nmea.sock";
  std::unique_ptr<sd::EventLoop> loop_;
};

TEST_F(NmeaFeedTest, EveryClientGetsEachFixWhole) {
  auto feed = NmeaFeed::Create(*loop_, path_);
  ASSERT_TRUE(feed.has_value()) << feed.error().ToString();
  struct stat info {};
  ASSERT_EQ(::stat(path_.c_str(), &info), 0);
  EXPECT_TRUE(S_ISSOCK(info.st_mode));
  EXPECT_EQ(info.st_mode & 0777, 0660u);

  UniqueFd a = Connect(), b = Connect();
  Spin();
  EXPECT_EQ((*feed)->clients(), 2u);
  (*feed)->Publish(SomeFix(42.0));
  (*feed)->Publish(SomeFix(42.5));
  const std::string want = FormatNmeaEpoch(SomeFix(42.0)) + FormatNmeaEpoch(SomeFix(42.5));
  EXPECT_EQ(ReadSome(a.get(), want.size()), want);
  EXPECT_EQ(ReadSome(b.get(), want.size()), want);

  feed->reset();
  EXPECT_FALSE(fs::exists(path_));      // the socket file goes with the feed
  EXPECT_EQ(ReadSome(a.get(), 1), "");  // and the clients are closed
}

TEST_F(NmeaFeedTest, AClientThatLeavesOrSpeaksIsHandled) {
  auto feed = NmeaFeed::Create(*loop_, path_);
  ASSERT_TRUE(feed.has_value()) << feed.error().ToString();
  UniqueFd talker = Connect();
  {
    UniqueFd leaver = Connect();
    Spin();
    EXPECT_EQ((*feed)->clients(), 2u);
  }
  ASSERT_EQ(::send(talker.get(), "?WATCH;\r\n", 9, 0), 9);  // read and ignored
  Spin();
  EXPECT_EQ((*feed)->clients(), 1u);
  (*feed)->Publish(SomeFix(1.0));
  const std::string want = FormatNmeaEpoch(SomeFix(1.0));
  EXPECT_EQ(ReadSome(talker.get(), want.size()), want);
}

TEST_F(NmeaFeedTest, AClientThatDoesNotReadIsDroppedNotWaitedFor) {
  auto feed = NmeaFeed::Create(*loop_, path_);
  ASSERT_TRUE(feed.has_value()) << feed.error().ToString();
  UniqueFd sleeper = Connect(), reader = Connect();
  Spin();
  ASSERT_EQ((*feed)->clients(), 2u);
  // Four fixes a second for hours: the sleeper's buffers fill long before.
  size_t published = 0;
  std::string received;
  char buffer[65536];
  while ((*feed)->clients() == 2 && published < 100000) {
    (*feed)->Publish(SomeFix(static_cast<double>(published % 80)));
    ++published;
    const ssize_t n = ::recv(reader.get(), buffer, sizeof buffer, MSG_DONTWAIT);
    if (n > 0) received.append(buffer, static_cast<size_t>(n));
  }
  EXPECT_EQ((*feed)->clients(), 1u) << published << " fixes published";
  EXPECT_LT(published, 100000u);
  // What the sleeper got is whole epochs only (all of one length here): no half was written.
  std::string slept;
  for (;;) {
    const ssize_t n = ::recv(sleeper.get(), buffer, sizeof buffer, MSG_DONTWAIT);
    if (n <= 0) break;
    slept.append(buffer, static_cast<size_t>(n));
  }
  const size_t epoch_size = FormatNmeaEpoch(SomeFix(0.0)).size();
  ASSERT_FALSE(slept.empty());
  EXPECT_EQ(slept.size() % epoch_size, 0u);
  for (size_t at = 0; at < slept.size(); at += epoch_size) {
    ASSERT_EQ(slept.compare(at, 6, "$GPGGA"), 0) << at;
  }
  EXPECT_FALSE(received.empty());
}

TEST_F(NmeaFeedTest, OutOfDescriptorsTheListenerRestsUntilTheNextFix) {
  auto feed = NmeaFeed::Create(*loop_, path_);
  ASSERT_TRUE(feed.has_value()) << feed.error().ToString();
  UniqueFd client = Connect();  // waits in the backlog
  const int lowest_free = ::dup(0);
  ::close(lowest_free);
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
  rlimit none_left = saved;
  none_left.rlim_cur = static_cast<rlim_t>(lowest_free);
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &none_left), 0);
  for (int i = 0; i < 5; ++i) (void)loop_->RunOnce(10'000);  // accept: EMFILE
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &saved), 0);
  Spin();
  EXPECT_EQ((*feed)->clients(), 0u);  // resting, not retrying in a loop
  (*feed)->Publish(SomeFix(1.0));     // the next fix wakes it
  Spin();
  EXPECT_EQ((*feed)->clients(), 1u);
}

TEST_F(NmeaFeedTest, AtMostSixteenClients) {
  auto feed = NmeaFeed::Create(*loop_, path_);
  ASSERT_TRUE(feed.has_value()) << feed.error().ToString();
  std::vector<UniqueFd> clients;
  for (size_t i = 0; i <= kMostNmeaClients; ++i) {
    clients.push_back(Connect());
    Spin();  // accepted before the backlog could fill
  }
  EXPECT_EQ((*feed)->clients(), kMostNmeaClients);
  EXPECT_EQ(ReadSome(clients.back().get(), 1), "");  // the one too many is closed
}

TEST_F(NmeaFeedTest, AStaleSocketIsReplacedAndALiveOneOrAnyOtherFileRefused) {
  Bound(path_);  // closed at once, its file left behind as a crash would
  ASSERT_TRUE(fs::exists(path_));
  auto feed = NmeaFeed::Create(*loop_, path_);
  ASSERT_TRUE(feed.has_value()) << feed.error().ToString();
  UniqueFd client = Connect();
  Spin();
  EXPECT_EQ((*feed)->clients(), 1u);
  feed->reset();

  UniqueFd live = Bound(path_);
  ASSERT_EQ(::listen(live.get(), 1), 0);
  auto taken = NmeaFeed::Create(*loop_, path_);
  ASSERT_FALSE(taken.has_value());
  EXPECT_EQ(taken.error().message,
            "NMEA socket " + path_.string() + ": another process listens there");
  EXPECT_TRUE(fs::exists(path_));
  live = UniqueFd();
  ::unlink(path_.c_str());

  const fs::path regular = temp_.path() / "notes.txt";
  std::ofstream(regular) << "keep me\n";
  auto refused = NmeaFeed::Create(*loop_, regular);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().message,
            "NMEA socket " + regular.string() + ": a file that is not a socket is there");
  EXPECT_EQ(fs::file_size(regular), 8u);
}

TEST_F(NmeaFeedTest, BadPathsSayWhatIsWrong) {
  auto relative = NmeaFeed::Create(*loop_, "nmea.sock");
  ASSERT_FALSE(relative.has_value());
  EXPECT_EQ(relative.error().message, "NMEA socket nmea.sock: want an absolute path");

  auto too_long = NmeaFeed::Create(*loop_, "/run/" + std::string(120, 'x'));
  ASSERT_FALSE(too_long.has_value());
  EXPECT_NE(too_long.error().message.find("longer than a Unix socket path may be (107 bytes)"),
            std::string::npos)
      << too_long.error().message;

  auto no_folder = NmeaFeed::Create(*loop_, temp_.path() / "missing" / "nmea.sock");
  ASSERT_FALSE(no_folder.has_value());
  EXPECT_NE(no_folder.error().message.find(": bind: No such file or directory"), std::string::npos)
      << no_folder.error().message;
}

TEST_F(NmeaFeedTest, ASocketMadeElsewhereIsServedAndItsFileLeft) {
  UniqueFd listener = Bound(path_);
  UniqueFd unlistened(::dup(listener.get()));
  auto refused = NmeaFeed::Adopt(*loop_, std::move(unlistened), "fd 3");
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().message, "NMEA socket fd 3: not a listening Unix stream socket");

  ASSERT_EQ(::listen(listener.get(), 4), 0);
  auto feed = NmeaFeed::Adopt(*loop_, std::move(listener), "passed by systemd");
  ASSERT_TRUE(feed.has_value()) << feed.error().ToString();
  EXPECT_TRUE((*feed)->adopted());
  UniqueFd client = Connect();
  Spin();
  (*feed)->Publish(SomeFix(3.0));
  const std::string want = FormatNmeaEpoch(SomeFix(3.0));
  EXPECT_EQ(ReadSome(client.get(), want.size()), want);
  feed->reset();
  EXPECT_TRUE(fs::exists(path_));
}

}  // namespace
}  // namespace rttloc::daemon
