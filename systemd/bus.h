// The names of the D-Bus API (DESIGN.md sec. 6, systemd/org.rttloc.Locator1.xml), opening a bus
// connection by name or address, and the one table that turns errors into D-Bus error names.
#ifndef RTTLOC_SYSTEMD_BUS_H_
#define RTTLOC_SYSTEMD_BUS_H_

#include <string>
#include <string_view>

#include "core/result.h"
#include "systemd/sd_ptr.h"

namespace rttloc::sd {

inline constexpr char kBusName[] = "org.rttloc.Locator1";
inline constexpr char kRootPath[] = "/org/rttloc/Locator1";
inline constexpr char kPositionPath[] = "/org/rttloc/Locator1/Position";
inline constexpr char kDevicePrefix[] = "/org/rttloc/Locator1/Device";
inline constexpr char kAccessPointPrefix[] = "/org/rttloc/Locator1/AccessPoint";
inline constexpr char kManagerInterface[] = "org.rttloc.Locator1.Manager";
inline constexpr char kPositionInterface[] = "org.rttloc.Locator1.Position";
inline constexpr char kDeviceInterface[] = "org.rttloc.Locator1.Device";
inline constexpr char kAccessPointInterface[] = "org.rttloc.Locator1.AccessPoint";

// Errors of our own; the freedesktop ones (InvalidArgs, AccessDenied) where they fit.
inline constexpr char kErrorNoFix[] = "org.rttloc.Locator1.Error.NoFix";
inline constexpr char kErrorNotSupported[] = "org.rttloc.Locator1.Error.NotSupported";
inline constexpr char kErrorBusy[] = "org.rttloc.Locator1.Error.Busy";
inline constexpr char kErrorInvalidConfig[] = "org.rttloc.Locator1.Error.InvalidConfig";
inline constexpr char kErrorFailed[] = "org.rttloc.Locator1.Error.Failed";
inline constexpr char kErrorInvalidArgs[] = "org.freedesktop.DBus.Error.InvalidArgs";
inline constexpr char kErrorAccessDenied[] = "org.freedesktop.DBus.Error.AccessDenied";

// "system", "session", or a D-Bus address ("unix:path=/run/x/bus"). The connection is a bus
// client, not yet attached to an event loop.
core::Result<SdBusPtr> OpenBus(std::string_view spec);

// The D-Bus error name for an error code: kParse and kInvalidArgument (a bad configuration or
// site file) are InvalidConfig, kUnsupported NotSupported, kBusy Busy, the rest Failed.
const char* BusErrorName(core::ErrorCode code);
// Fills `error` (name from BusErrorName, the error's message) and returns the negative errno that
// sd-bus handlers return for it.
int SetBusError(sd_bus_error* error, const core::Error& cause);

// Object path of an AccessPoint (BSSID as 12 lowercase hex digits) and of a Device (ifindex).
std::string AccessPointPath(std::string_view hex12);
std::string DevicePath(int ifindex);

}  // namespace rttloc::sd

#endif  // RTTLOC_SYSTEMD_BUS_H_
