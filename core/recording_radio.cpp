#include "core/recording_radio.h"

#include <algorithm>

namespace rttloc::core {

RecordingRadio::RecordingRadio(Radio& inner, std::ostream& out,
                               const std::optional<ReplayHeader>& header)
    : inner_(inner), device_(dynamic_cast<DeviceRadio*>(&inner)), out_(out), writer_(out) {
  if (header) writer_.WriteHeader(*header);
  out_.flush();
}

std::vector<RadioEvent> RecordingRadio::Poll(double now_s) {
  std::vector<RadioEvent> events = inner_.Poll(now_s);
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
