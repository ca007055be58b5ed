// A thin RAII layer over sd-event (DESIGN.md sec. 8: one thread, one loop). Every registration
// returns a move-only source object; destroying it disables and releases the sd-event source. The
// callback lives in a heap node that the C trampoline reaches through `userdata`, and the
// trampoline catches everything: no exception crosses into libsystemd, and the loop keeps running.
// Timers use CLOCK_BOOTTIME (it counts across suspend, like nl80211's timestamps).
#ifndef RTTLOC_SYSTEMD_EVENT_LOOP_H_
#define RTTLOC_SYSTEMD_EVENT_LOOP_H_

#include <time.h>

#include <cstdint>
#include <functional>
#include <memory>

#include "core/result.h"
#include "systemd/sd_ptr.h"

namespace rttloc::sd {

inline constexpr clockid_t kLoopClock = CLOCK_BOOTTIME;

// Reads a clock now, in microseconds.
uint64_t ClockUsec(clockid_t clock);
// Translates an errno-style negative return into an Error with `what` as context.
core::Error SdError(int negative_errno, const std::string& what);

// What all sources share: ownership of the sd-event source and of the callback it calls.
class EventSource {
 public:
  EventSource() = default;
  EventSource(EventSource&&) = default;
  EventSource& operator=(EventSource&& other) noexcept {
    source_.reset();  // before its callback node goes
    node_ = std::move(other.node_);
    source_ = std::move(other.source_);
    return *this;
  }
  explicit operator bool() const { return source_ != nullptr; }
  sd_event_source* get() const { return source_.get(); }

 protected:
  struct Node {
    std::function<void(uint32_t)> callback;  // the argument: revents for I/O, 0 otherwise
  };
  std::unique_ptr<Node> node_;  // destroyed after source_ (declared first)
  SdEventSourcePtr source_;
  friend class EventLoop;
};

// A one-shot timer that can be re-armed from anywhere, including its own callback.
class Timer : public EventSource {
 public:
  // Fires once at `deadline_usec` on kLoopClock (at once if it has passed).
  core::Result<void> ArmAt(uint64_t deadline_usec);
  void Disarm();
  bool armed() const;
};

// A callback that runs once in the loop's next iteration after each Schedule(), however often
// Schedule() was called: how PropertiesChanged signals are batched.
class Deferred : public EventSource {
 public:
  void Schedule();
  bool scheduled() const;
};

class IoWatch : public EventSource {};
class SignalWatch : public EventSource {};

class EventLoop {
 public:
  static core::Result<std::unique_ptr<EventLoop>> Create();
  ~EventLoop();
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;

  sd_event* get() const { return event_.get(); }
  uint64_t NowUsec() const { return ClockUsec(kLoopClock); }

  // `accuracy_usec` is how late sd-event may fire the timer to coalesce wakeups (not 0: 1 us is
  // the finest); the timer starts disarmed.
  core::Result<Timer> AddTimer(std::function<void()> callback, uint64_t accuracy_usec = 1);
  core::Result<Deferred> AddDeferred(std::function<void()> callback);
  // `events` is EPOLLIN and friends; the callback gets the revents.
  core::Result<IoWatch> AddIo(int fd, uint32_t events, std::function<void(uint32_t)> callback);
  // Blocks the signal for the process and delivers it through the loop.
  core::Result<SignalWatch> AddSignal(int signal, std::function<void()> callback);

  // Sends WATCHDOG=1 at half of $WATCHDOG_USEC when the service manager asked for it; returns
  // whether it did.
  core::Result<bool> EnableWatchdog();

  // Runs until Exit(); returns the code given to Exit.
  core::Result<int> Run();
  // Processes what is pending, waiting at most `timeout_usec` (for tests).
  core::Result<void> RunOnce(uint64_t timeout_usec);
  void Exit(int code);

 private:
  EventLoop() = default;
  SdEventPtr event_;
};

}  // namespace rttloc::sd

#endif  // RTTLOC_SYSTEMD_EVENT_LOOP_H_
