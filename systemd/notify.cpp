#include "systemd/notify.h"

#include <systemd/sd-daemon.h>

#include <string_view>

#include "systemd/event_loop.h"

namespace rttloc::sd {
namespace {

// STATUS= ends at the first newline: keep the status to one line.
std::string OneLine(std::string_view text) {
  std::string line(text.substr(0, text.find('\n')));
  return line;
}

bool Send(const std::string& message) { return sd_notify(0, message.c_str()) > 0; }

}  // namespace

bool NotifyReady(const std::string& status) { return Send("READY=1\nSTATUS=" + OneLine(status)); }

bool NotifyStatus(const std::string& status) { return Send("STATUS=" + OneLine(status)); }

bool NotifyReloading(const std::string& status) {
  // MONOTONIC_USEC is what systemd >= 253 wants with RELOADING=1; older ones ignore it.
  return Send("RELOADING=1\nMONOTONIC_USEC=" + std::to_string(ClockUsec(CLOCK_MONOTONIC)) +
              "\nSTATUS=" + OneLine(status));
}

bool NotifyStopping(const std::string& status) {
  return Send("STOPPING=1\nSTATUS=" + OneLine(status));
}

}  // namespace rttloc::sd
