#include "systemd/event_loop.h"

#include <gtest/gtest.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

namespace rttloc::sd {
namespace {

std::unique_ptr<EventLoop> NewLoop() {
  auto loop = EventLoop::Create();
  EXPECT_TRUE(loop.has_value());
  return std::move(*loop);
}

TEST(EventLoopTest, TimerFiresOnceAtItsDeadlineAndCanReArmItself) {
  auto loop = NewLoop();
  std::vector<uint64_t> fired_usec;
  Timer* self = nullptr;
  auto timer = loop->AddTimer([&] {
    fired_usec.push_back(loop->NowUsec());
    if (fired_usec.size() < 3) {
      ASSERT_TRUE(self->ArmAt(loop->NowUsec() + 2000).has_value());
    } else {
      loop->Exit(7);
    }
  });
  ASSERT_TRUE(timer.has_value());
  self = &*timer;
  EXPECT_FALSE(timer->armed());
  const uint64_t start = loop->NowUsec();
  ASSERT_TRUE(timer->ArmAt(start + 5000).has_value());
  EXPECT_TRUE(timer->armed());
  auto code = loop->Run();
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 7);
  ASSERT_EQ(fired_usec.size(), 3u);
  EXPECT_GE(fired_usec[0], start + 5000);
  EXPECT_GE(fired_usec[1], fired_usec[0] + 2000);
  EXPECT_FALSE(timer->armed());  // one-shot
}

TEST(EventLoopTest, DisarmedTimerDoesNotFire) {
  auto loop = NewLoop();
  int fired = 0;
  auto timer = loop->AddTimer([&] { ++fired; });
  ASSERT_TRUE(timer.has_value());
  ASSERT_TRUE(timer->ArmAt(loop->NowUsec()).has_value());
  timer->Disarm();
  ASSERT_TRUE(loop->RunOnce(20000).has_value());
  EXPECT_EQ(fired, 0);
}

TEST(EventLoopTest, DeferredRunsOnceForManySchedules) {
  auto loop = NewLoop();
  int runs = 0;
  auto deferred = loop->AddDeferred([&] { ++runs; });
  ASSERT_TRUE(deferred.has_value());
  ASSERT_TRUE(loop->RunOnce(0).has_value());
  EXPECT_EQ(runs, 0);  // not scheduled: never runs
  deferred->Schedule();
  deferred->Schedule();
  deferred->Schedule();
  EXPECT_TRUE(deferred->scheduled());
  ASSERT_TRUE(loop->RunOnce(0).has_value());
  ASSERT_TRUE(loop->RunOnce(0).has_value());
  EXPECT_EQ(runs, 1);
  EXPECT_FALSE(deferred->scheduled());
  deferred->Schedule();
  ASSERT_TRUE(loop->RunOnce(0).has_value());
  EXPECT_EQ(runs, 2);
}

TEST(EventLoopTest, IoWatchSeesReadableFdAndDestroyingItStopsDelivery) {
  auto loop = NewLoop();
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  std::string got;
  auto watch = loop->AddIo(fds[0], EPOLLIN, [&](uint32_t revents) {
    EXPECT_TRUE(revents & EPOLLIN);
    char buffer[16];
    const ssize_t n = read(fds[0], buffer, sizeof(buffer));
    if (n > 0) got.append(buffer, static_cast<size_t>(n));
  });
  ASSERT_TRUE(watch.has_value());
  ASSERT_EQ(write(fds[1], "abc", 3), 3);
  ASSERT_TRUE(loop->RunOnce(100000).has_value());
  EXPECT_EQ(got, "abc");
  *watch = IoWatch();  // released
  ASSERT_EQ(write(fds[1], "d", 1), 1);
  ASSERT_TRUE(loop->RunOnce(10000).has_value());
  EXPECT_EQ(got, "abc");
  close(fds[0]);
  close(fds[1]);
}

TEST(EventLoopTest, SignalIsDeliveredThroughTheLoop) {
  auto loop = NewLoop();
  int hups = 0;
  auto watch = loop->AddSignal(SIGUSR1, [&] { ++hups; });
  ASSERT_TRUE(watch.has_value());
  ASSERT_EQ(kill(getpid(), SIGUSR1), 0);  // blocked: pending until the loop reads it
  for (int i = 0; i < 10 && hups == 0; ++i) ASSERT_TRUE(loop->RunOnce(100000).has_value());
  EXPECT_EQ(hups, 1);
}

TEST(EventLoopTest, ExceptionInACallbackIsContainedAndTheLoopGoesOn) {
  auto loop = NewLoop();
  int after = 0;
  auto thrower = loop->AddDeferred([] { throw std::runtime_error("boom"); });
  auto next = loop->AddDeferred([&] { ++after; });
  ASSERT_TRUE(thrower.has_value() && next.has_value());
  thrower->Schedule();
  ASSERT_TRUE(loop->RunOnce(0).has_value());
  next->Schedule();
  ASSERT_TRUE(loop->RunOnce(0).has_value());
  EXPECT_EQ(after, 1);
  thrower->Schedule();  // still usable: not disabled by the failure
  EXPECT_TRUE(thrower->scheduled());
}

TEST(EventLoopTest, WatchdogIsOffWithoutAServiceManager) {
  unsetenv("WATCHDOG_USEC");
  auto loop = NewLoop();
  auto enabled = loop->EnableWatchdog();
  ASSERT_TRUE(enabled.has_value());
  EXPECT_FALSE(*enabled);
}

TEST(EventLoopTest, WatchdogPingsTheNotifySocketAtHalfThePeriod) {
  const std::string path = "/tmp/rttloc-watchdog-" + std::to_string(getpid()) + ".sock";
  unlink(path.c_str());
  const int sock = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(sock, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  ASSERT_EQ(bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  setenv("NOTIFY_SOCKET", path.c_str(), 1);
  setenv("WATCHDOG_USEC", "40000", 1);  // pings every 20 ms
  setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);

  auto loop = NewLoop();
  auto enabled = loop->EnableWatchdog();
  ASSERT_TRUE(enabled.has_value());
  EXPECT_TRUE(*enabled);
  std::string got;
  auto watch = loop->AddIo(sock, EPOLLIN, [&](uint32_t) {
    char buffer[256];
    const ssize_t n = recv(sock, buffer, sizeof(buffer), 0);
    if (n > 0) got.assign(buffer, static_cast<size_t>(n));
    loop->Exit(0);
  });
  ASSERT_TRUE(watch.has_value());
  auto stop = loop->AddTimer([&] { loop->Exit(1); });
  ASSERT_TRUE(stop->ArmAt(loop->NowUsec() + 2'000'000).has_value());
  auto code = loop->Run();
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << "no WATCHDOG=1 within 2 s";
  EXPECT_EQ(got, "WATCHDOG=1");
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  unsetenv("WATCHDOG_PID");
  close(sock);
  unlink(path.c_str());
}

}  // namespace
}  // namespace rttloc::sd
