#include "systemd/bus.h"

#include <cerrno>

#include "systemd/event_loop.h"

namespace rttloc::sd {

using core::ErrorCode;
using core::MakeError;

core::Result<SdBusPtr> OpenBus(std::string_view spec) {
  sd_bus* bus = nullptr;
  if (spec == "system") {
    const int r = sd_bus_open_system(&bus);
    if (r < 0) return SdError(r, "cannot connect to the system bus");
    return SdBusPtr(bus);
  }
  if (spec == "session") {
    const int r = sd_bus_open_user(&bus);
    if (r < 0) return SdError(r, "cannot connect to the session bus");
    return SdBusPtr(bus);
  }
  if (spec.find(':') == std::string_view::npos) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "bus '" + std::string(spec) + "' is not system, session or a D-Bus address");
  }
  int r = sd_bus_new(&bus);
  if (r < 0) return SdError(r, "sd_bus_new");
  SdBusPtr owned(bus);
  const std::string address(spec);
  if ((r = sd_bus_set_address(bus, address.c_str())) < 0) {
    return SdError(r, "bad bus address '" + address + "'");
  }
  if ((r = sd_bus_set_bus_client(bus, 1)) < 0) return SdError(r, "sd_bus_set_bus_client");
  if ((r = sd_bus_negotiate_creds(bus, 1, SD_BUS_CREDS_EUID | SD_BUS_CREDS_PID)) < 0) {
    return SdError(r, "sd_bus_negotiate_creds");
  }
  if ((r = sd_bus_start(bus)) < 0) return SdError(r, "cannot connect to " + address);
  return owned;
}

const char* BusErrorName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kParse:
    case ErrorCode::kInvalidArgument:
      return kErrorInvalidConfig;
    case ErrorCode::kUnsupported:
      return kErrorNotSupported;
    case ErrorCode::kBusy:
      return kErrorBusy;
    case ErrorCode::kNotFound:
    case ErrorCode::kIo:
    case ErrorCode::kKernel:
    case ErrorCode::kInternal:
      return kErrorFailed;
  }
  return kErrorFailed;
}

int SetBusError(sd_bus_error* error, const core::Error& cause) {
  sd_bus_error_set(error, BusErrorName(cause.code), cause.message.c_str());
  return -EINVAL;  // sd-bus replies with the error set above, not with this errno
}

std::string AccessPointPath(std::string_view hex12) {
  return std::string(kAccessPointPrefix) + "/" + std::string(hex12);
}

std::string DevicePath(int ifindex) {
  return std::string(kDevicePrefix) + "/" + std::to_string(ifindex);
}

}  // namespace rttloc::sd
