// The sd_notify protocol (sd_notify(3)): READY=1 once the bus name is owned, STATUS= lines,
// RELOADING=1 around a reload, STOPPING=1 at shutdown. The watchdog is sd-event's
// (EventLoop::EnableWatchdog). Each call returns whether a service manager is listening
// ($NOTIFY_SOCKET set); without one they do nothing.
#ifndef RTTLOC_SYSTEMD_NOTIFY_H_
#define RTTLOC_SYSTEMD_NOTIFY_H_

#include <string>

namespace rttloc::sd {

bool NotifyReady(const std::string& status);
bool NotifyStatus(const std::string& status);
bool NotifyReloading(const std::string& status);
bool NotifyStopping(const std::string& status);

}  // namespace rttloc::sd

#endif  // RTTLOC_SYSTEMD_NOTIFY_H_
