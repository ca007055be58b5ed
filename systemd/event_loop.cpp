#include "systemd/event_loop.h"

#include <csignal>
#include <cstring>
#include <exception>

#include "systemd/log.h"

namespace rttloc::sd {
namespace {

using core::ErrorCode;
using core::MakeError;
using core::Result;

using Node = std::function<void(uint32_t)>;

// The one place a callback's exception is stopped: logged, and the loop goes on.
void Invoke(void* userdata, uint32_t argument) {
  try {
    (*static_cast<Node*>(userdata))(argument);
  } catch (const std::exception& e) {
    Log(LogLevel::kError, "event callback failed: %s, ignoring", e.what());
  } catch (...) {
    Log(LogLevel::kError, "event callback failed with an unknown exception, ignoring");
  }
}

int OnTime(sd_event_source*, uint64_t, void* userdata) {
  Invoke(userdata, 0);
  return 0;
}
int OnDefer(sd_event_source*, void* userdata) {
  Invoke(userdata, 0);
  return 0;
}
int OnIo(sd_event_source*, int, uint32_t revents, void* userdata) {
  Invoke(userdata, revents);
  return 0;
}
int OnSignal(sd_event_source*, const struct signalfd_siginfo*, void* userdata) {
  Invoke(userdata, 0);
  return 0;
}

}  // namespace

uint64_t ClockUsec(clockid_t clock) {
  struct timespec ts {};
  clock_gettime(clock, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1'000'000u + static_cast<uint64_t>(ts.tv_nsec) / 1000u;
}

core::Error SdError(int negative_errno, const std::string& what) {
  const int err = negative_errno < 0 ? -negative_errno : negative_errno;
  return MakeError(ErrorCode::kKernel, what + ": " + std::strerror(err), err);
}

Result<void> Timer::ArmAt(uint64_t deadline_usec) {
  if (!source_) return MakeError(ErrorCode::kInternal, "timer not created");
  int r = sd_event_source_set_time(source_.get(), deadline_usec);
  if (r < 0) return SdError(r, "sd_event_source_set_time");
  r = sd_event_source_set_enabled(source_.get(), SD_EVENT_ONESHOT);
  if (r < 0) return SdError(r, "sd_event_source_set_enabled");
  return core::Ok();
}

void Timer::Disarm() {
  if (source_) (void)sd_event_source_set_enabled(source_.get(), SD_EVENT_OFF);
}

bool Timer::armed() const {
  int enabled = SD_EVENT_OFF;
  return source_ && sd_event_source_get_enabled(source_.get(), &enabled) >= 0 &&
         enabled != SD_EVENT_OFF;
}

void Deferred::Schedule() {
  if (source_) (void)sd_event_source_set_enabled(source_.get(), SD_EVENT_ONESHOT);
}

bool Deferred::scheduled() const {
  int enabled = SD_EVENT_OFF;
  return source_ && sd_event_source_get_enabled(source_.get(), &enabled) >= 0 &&
         enabled != SD_EVENT_OFF;
}

Result<std::unique_ptr<EventLoop>> EventLoop::Create() {
  sd_event* event = nullptr;
  const int r = sd_event_new(&event);
  if (r < 0) return SdError(r, "sd_event_new");
  std::unique_ptr<EventLoop> loop(new EventLoop());
  loop->event_.reset(event);
  return loop;
}

EventLoop::~EventLoop() = default;

Result<Timer> EventLoop::AddTimer(std::function<void()> callback, uint64_t accuracy_usec) {
  Timer timer;
  timer.node_ = std::make_unique<EventSource::Node>(
      EventSource::Node{[cb = std::move(callback)](uint32_t) { cb(); }});
  sd_event_source* source = nullptr;
  const int r =
      sd_event_add_time(event_.get(), &source, kLoopClock, UINT64_MAX,
                        accuracy_usec == 0 ? 1 : accuracy_usec, OnTime, &timer.node_->callback);
  if (r < 0) return SdError(r, "sd_event_add_time");
  timer.source_.reset(source);
  (void)sd_event_source_set_enabled(source, SD_EVENT_OFF);
  return timer;
}

Result<Deferred> EventLoop::AddDeferred(std::function<void()> callback) {
  Deferred deferred;
  deferred.node_ = std::make_unique<EventSource::Node>(
      EventSource::Node{[cb = std::move(callback)](uint32_t) { cb(); }});
  sd_event_source* source = nullptr;
  const int r = sd_event_add_defer(event_.get(), &source, OnDefer, &deferred.node_->callback);
  if (r < 0) return SdError(r, "sd_event_add_defer");
  deferred.source_.reset(source);
  (void)sd_event_source_set_enabled(source, SD_EVENT_OFF);
  return deferred;
}

Result<IoWatch> EventLoop::AddIo(int fd, uint32_t events, std::function<void(uint32_t)> callback) {
  IoWatch watch;
  watch.node_ = std::make_unique<EventSource::Node>(EventSource::Node{std::move(callback)});
  sd_event_source* source = nullptr;
  const int r = sd_event_add_io(event_.get(), &source, fd, events, OnIo, &watch.node_->callback);
  if (r < 0) return SdError(r, "sd_event_add_io");
  watch.source_.reset(source);
  return watch;
}

Result<SignalWatch> EventLoop::AddSignal(int signal, std::function<void()> callback) {
  SignalWatch watch;
  watch.node_ = std::make_unique<EventSource::Node>(
      EventSource::Node{[cb = std::move(callback)](uint32_t) { cb(); }});
  // An inherited SIG_IGN (a background job of a non-interactive shell) would discard the signal
  // even while blocked: asking for it means wanting it.
  struct sigaction action {};
  action.sa_handler = SIG_DFL;
  sigemptyset(&action.sa_mask);
  (void)sigaction(signal, &action, nullptr);
  sd_event_source* source = nullptr;
  const int r = sd_event_add_signal(event_.get(), &source, signal | SD_EVENT_SIGNAL_PROCMASK,
                                    OnSignal, &watch.node_->callback);
  if (r < 0) return SdError(r, std::string("sd_event_add_signal ") + strsignal(signal));
  watch.source_.reset(source);
  return watch;
}

Result<bool> EventLoop::EnableWatchdog() {
  const int r = sd_event_set_watchdog(event_.get(), 1);
  if (r < 0) return SdError(r, "sd_event_set_watchdog");
  return r > 0;
}

Result<int> EventLoop::Run() {
  const int r = sd_event_loop(event_.get());
  if (r < 0) return SdError(r, "sd_event_loop");
  return r;
}

Result<void> EventLoop::RunOnce(uint64_t timeout_usec) {
  const int r = sd_event_run(event_.get(), timeout_usec);
  if (r < 0) return SdError(r, "sd_event_run");
  return core::Ok();
}

void EventLoop::Exit(int code) { (void)sd_event_exit(event_.get(), code); }

}  // namespace rttloc::sd
