#include "core/recording_radio.h"

#include <algorithm>
#include <utility>

namespace rttloc::core {

RecordingRadio::RecordingRadio(Radio& inner, std::ostream& out,
                               const std::optional<ReplayHeader>& header, std::string device)
    : inner_(inner),
      device_(dynamic_cast<DeviceRadio*>(&inner)),
      out_(out),
      writer_(out),
      fixed_device_(std::move(device)) {
  if (header) writer_.WriteHeader(*header);
  out_.flush();
}

std::vector<RadioEvent> RecordingRadio::Poll(double now_s) {
  std::vector<RadioEvent> events = inner_.Poll(now_s);
  const std::optional<DeviceIdentity> identity = Identity();
  if (identity && !identity->name.empty() && identity->name != written_device_) {
    // Before this poll's events, which are the new device's.
    double t_s = now_s;
    for (const RadioEvent& event : events) {
      t_s = std::min(t_s, std::visit([](const auto& e) { return e.t_s; }, event));
    }
    if (last_t_s_) t_s = std::max(t_s, *last_t_s_);
    last_t_s_ = t_s;
    writer_.Write(DeviceEvent{t_s, identity->name});
    written_device_ = identity->name;
    out_.flush();
  }
  for (const RadioEvent& event : events) {
    // A replay is ordered by t: a range stamped with its (slightly earlier) measurement time
    // never goes before what was already written.
    std::visit(
        [&](auto copy) {
          if (last_t_s_) copy.t_s = std::max(copy.t_s, *last_t_s_);
          last_t_s_ = copy.t_s;
          writer_.Write(copy);
        },
        event);
    ++written_;
  }
  if (!events.empty()) out_.flush();
  return events;
}

}  // namespace rttloc::core
