#include "daemon/offset_book.h"

#include <utility>

namespace rttloc::daemon {
namespace {

std::string DeviceList(const core::OffsetState& state) {
  std::string out;
  for (const core::DeviceOffsets& entry : state.devices) {
    if (!out.empty()) out += ", ";
    out += entry.device.empty() ? std::string("an unknown device") : "'" + entry.device + "'";
  }
  return out;
}

}  // namespace

OffsetBook::OffsetBook(core::OffsetState stored, std::string source)
    : stored_(std::move(stored)), source_(std::move(source)) {}

OffsetBook::Change OffsetBook::Sync(const std::optional<std::string>& device,
                                    core::Pipeline& pipeline, uint64_t now_usec) {
  Change change;
  if (!device) return change;
  if (device_) {
    if (*device_ == *device) return change;
    if (device_->empty() || device->empty()) {
      // Either side does not say: the same device, as far as anyone can tell.
      if (!device->empty()) device_ = *device;
      return change;
    }
    core::PutDeviceOffsets(stored_, pipeline.Learned(*device_, now_usec));
    change.warnings.push_back("the Wi-Fi device changed from '" + *device_ + "' to '" + *device +
                              "': what was learned is kept for the former, and learning starts "
                              "again from what is known of the latter");
    change.stored_changed = true;
    pipeline.ForgetLearned();
  }
  device_ = *device;
  core::DeviceOffsets* entry = core::FindDeviceOffsets(stored_, *device);
  if (entry == nullptr) {
    if (!stored_.devices.empty()) {
      change.infos.push_back(
          source_ + " holds no offsets learned with " +
          (device->empty() ? std::string("this Wi-Fi device") : "Wi-Fi device '" + *device + "'") +
          " (only with " + DeviceList(stored_) + ", which are kept): learning starts again");
    }
    return change;
  }
  std::string line =
      "restored " + std::to_string(entry->offsets.size()) + " learned offsets from " + source_;
  if (!entry->device.empty()) {
    line += " (Wi-Fi device '" + entry->device + "')";
  } else if (!device->empty()) {
    // Offsets of an unknown device (a version-1 file): this one's from now on.
    line += " (learned with a Wi-Fi device that did not say which: now kept for '" + *device + "')";
    entry->device = *device;
    change.stored_changed = true;
  }
  if (const size_t p0s = pipeline.RestoreLearned(*entry); p0s > 0) {
    line += ", and " + std::to_string(p0s) + " RSSI P0s";
  }
  change.infos.push_back(line);
  return change;
}

size_t OffsetBook::Forget(core::Pipeline& pipeline) {
  size_t forgotten = core::PersistableOffsets(pipeline.Offsets()).size();
  for (const core::DeviceOffsets& entry : stored_.devices) {
    if (!device_ || entry.device != *device_) forgotten += entry.offsets.size();
  }
  stored_.devices.clear();
  pipeline.ForgetLearned();
  return forgotten;
}

core::OffsetState OffsetBook::ToSave(const core::Pipeline& pipeline, uint64_t now_usec) const {
  core::OffsetState state = stored_;
  state.site_name = pipeline.site().name;
  state.written_usec = now_usec;
  if (device_) core::PutDeviceOffsets(state, pipeline.Learned(*device_, now_usec));
  return state;
}

}  // namespace rttloc::daemon
