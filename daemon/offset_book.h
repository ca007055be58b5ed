// Which Wi-Fi device's learned offsets a running pipeline holds, and those of every other device
// rttlocd has ranged with on the site (core/offset_state.h). Passive: the daemon calls Sync each
// step with the backend's device and writes ToSave to the state file.
#ifndef RTTLOC_DAEMON_OFFSET_BOOK_H_
#define RTTLOC_DAEMON_OFFSET_BOOK_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/offset_state.h"
#include "core/pipeline.h"

namespace rttloc::daemon {

class OffsetBook {
 public:
  OffsetBook() = default;
  // `stored`: what the state file holds for the site (or a reload carried); `source` names it in
  // log lines.
  OffsetBook(core::OffsetState stored, std::string source);

  struct Change {
    std::vector<std::string> infos, warnings;  // one sentence each, for the log
    // What ToSave writes changed (the former device's offsets, or an unknown device's now this
    // one's): worth writing at once.
    bool stored_changed = false;
  };
  // Once the backend knows its device (`device`; nullopt: not yet), gives the pipeline that
  // device's stored offsets. When the device changes under a running pipeline, keeps what the
  // pipeline learned as the previous device's, makes it forget, and gives it the new device's.
  // An unknown device (empty) is taken for whichever device is known.
  Change Sync(const std::optional<std::string>& device, core::Pipeline& pipeline,
              uint64_t now_usec);
  // Forgets every device's learned offsets, the pipeline's too (the site's stay); how many.
  size_t Forget(core::Pipeline& pipeline);
  // The device whose offsets the pipeline holds; nullopt before the first Sync with a device.
  const std::optional<std::string>& device() const { return device_; }
  // Every device's offsets, the pipeline's as device()'s (when it is known), to be written.
  core::OffsetState ToSave(const core::Pipeline& pipeline, uint64_t now_usec) const;

 private:
  core::OffsetState stored_;
  std::string source_;
  std::optional<std::string> device_;
};

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_OFFSET_BOOK_H_
