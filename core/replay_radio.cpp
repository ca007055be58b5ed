#include "core/replay_radio.h"

#include <algorithm>
#include <cmath>

#include "core/band.h"

namespace rttloc::core {

ReplayRadio::ReplayRadio(Replay replay) : replay_(std::move(replay)) {
  capabilities_.max_peers = 64;
  capabilities_.one_sided = false;
  capabilities_.two_sided = false;
  capabilities_.can_range_dfs = false;
  for (const RangeEvent& event : replay_.ranges) {
    for (const RangeResult& result : event.results) {
      if (result.status != RangeStatus::kSuccess) continue;
      (result.mode == RangingMode::kOneSided ? capabilities_.one_sided : capabilities_.two_sided) =
          true;
      const auto band = SubBandFromFrequency(result.freq_mhz);
      if (band && IsDfs(*band)) capabilities_.can_range_dfs = true;
    }
  }
  device_ = replay_.FirstDevice();
  if (!device_.empty()) next_device_ = 1;
}

Result<void> ReplayRadio::StartRanging(const RangeRequest& request, double now_s) {
  if (pending_) return MakeError(ErrorCode::kBusy, "a ranging request is already in flight");
  while (next_range_ < replay_.ranges.size() && replay_.ranges[next_range_].t_s < now_s) {
    ++next_range_;
  }
  if (next_range_ >= replay_.ranges.size()) {
    return MakeError(ErrorCode::kNotFound,
                     "the recording has no range event after t=" + std::to_string(now_s) + " s");
  }
  const RangeEvent& recorded = replay_.ranges[next_range_++];
  RangeEvent answer;
  answer.t_s = recorded.t_s;
  for (const RangeTarget& target : request.targets) {
    auto it = std::find_if(recorded.results.begin(), recorded.results.end(),
                           [&](const RangeResult& r) { return r.bssid == target.bssid; });
    if (it != recorded.results.end()) {
      answer.results.push_back(*it);
      continue;
    }
    RangeResult silent;
    silent.bssid = target.bssid;
    silent.status = RangeStatus::kNoResponse;
    silent.mode = target.mode;
    silent.freq_mhz = target.freq_mhz;
    silent.bw_mhz = target.bw_mhz;
    silent.attempts = request.burst_size;
    answer.results.push_back(std::move(silent));
  }
  pending_ = std::move(answer);
  return Ok();
}

Result<void> ReplayRadio::StartScan(double /*now_s*/) { return Ok(); }

std::optional<double> ReplayRadio::NextEventTime() const {
  std::optional<double> next;
  if (next_scan_ < replay_.scans.size()) next = replay_.scans[next_scan_].t_s;
  if (pending_) next = next ? std::min(*next, pending_->t_s) : pending_->t_s;
  return next;
}

std::vector<RadioEvent> ReplayRadio::Poll(double now_s) {
  while (next_device_ < replay_.devices.size() && replay_.devices[next_device_].t_s <= now_s) {
    device_ = replay_.devices[next_device_++].device;
  }
  std::vector<RadioEvent> events;
  while (true) {
    const bool scan_due =
        next_scan_ < replay_.scans.size() && replay_.scans[next_scan_].t_s <= now_s;
    const bool range_due = pending_ && pending_->t_s <= now_s;
    if (!scan_due && !range_due) break;
    // Scans first at equal times, as in the file.
    if (scan_due && (!range_due || replay_.scans[next_scan_].t_s <= pending_->t_s)) {
      events.emplace_back(replay_.scans[next_scan_++]);
    } else {
      events.emplace_back(std::move(*pending_));
      pending_.reset();
    }
  }
  return events;
}

bool ReplayRadio::Finished() const {
  return !pending_ && next_scan_ >= replay_.scans.size() && next_range_ >= replay_.ranges.size();
}

}  // namespace rttloc::core
