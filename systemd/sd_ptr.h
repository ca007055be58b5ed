// Owning pointers for libsystemd objects: each deleter is the object's unref (or flush-close) call,
// so a failed set-up path releases what it made.
#ifndef RTTLOC_SYSTEMD_SD_PTR_H_
#define RTTLOC_SYSTEMD_SD_PTR_H_

#include <systemd/sd-bus.h>
#include <systemd/sd-event.h>

#include <memory>

namespace rttloc::sd {

struct SdEventDeleter {
  void operator()(sd_event* e) const { sd_event_unref(e); }
};
struct SdEventSourceDeleter {
  void operator()(sd_event_source* s) const { sd_event_source_disable_unref(s); }
};
struct SdBusDeleter {
  void operator()(sd_bus* b) const { sd_bus_flush_close_unref(b); }
};
struct SdBusSlotDeleter {
  void operator()(sd_bus_slot* s) const { sd_bus_slot_unref(s); }
};
struct SdBusMessageDeleter {
  void operator()(sd_bus_message* m) const { sd_bus_message_unref(m); }
};
struct SdBusCredsDeleter {
  void operator()(sd_bus_creds* c) const { sd_bus_creds_unref(c); }
};

using SdEventPtr = std::unique_ptr<sd_event, SdEventDeleter>;
using SdEventSourcePtr = std::unique_ptr<sd_event_source, SdEventSourceDeleter>;
using SdBusPtr = std::unique_ptr<sd_bus, SdBusDeleter>;
using SdBusSlotPtr = std::unique_ptr<sd_bus_slot, SdBusSlotDeleter>;
using SdBusMessagePtr = std::unique_ptr<sd_bus_message, SdBusMessageDeleter>;
using SdBusCredsPtr = std::unique_ptr<sd_bus_creds, SdBusCredsDeleter>;

// An sd_bus_error that frees itself.
class BusErrorHolder {
 public:
  BusErrorHolder() = default;
  ~BusErrorHolder() { sd_bus_error_free(&error_); }
  BusErrorHolder(const BusErrorHolder&) = delete;
  BusErrorHolder& operator=(const BusErrorHolder&) = delete;
  sd_bus_error* get() { return &error_; }
  const sd_bus_error* get() const { return &error_; }
  bool is_set() const { return sd_bus_error_is_set(&error_); }

 private:
  sd_bus_error error_ = SD_BUS_ERROR_NULL;
};

}  // namespace rttloc::sd

#endif  // RTTLOC_SYSTEMD_SD_PTR_H_
