// What the D-Bus service publishes, made from the pipeline's state: fixes, AccessPoint objects and
// downsampled posteriors for maps. Pure conversions (time is passed in), so they are tested
// without a bus.
#ifndef RTTLOC_DAEMON_SNAPSHOT_H_
#define RTTLOC_DAEMON_SNAPSHOT_H_

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/grid_map.h"
#include "core/pipeline.h"
#include "core/radio.h"
#include "systemd/locator_service.h"

namespace rttloc::daemon {

// CLOCK_REALTIME microseconds of a time on the backend's clock.
using RealtimeOf = std::function<uint64_t(double backend_s)>;

// A fix as published; UsedAps counts the site APs (not BSSIDs) whose ranges went in. Truth (from
// a simulation or a recording) is added when `truth` knows the fix's time.
sd::PositionFix MakePositionFix(const core::Fix& fix, const core::Pipeline& pipeline,
                                uint64_t timestamp_usec, const core::TruthSource* truth);

// One object per site BSSID seen (in a scan or while ranging) within `forget_s` before `now_s`.
std::vector<sd::AccessPointInfo> MakeAccessPoints(const core::Pipeline& pipeline, double now_s,
                                                  double forget_s, const RealtimeOf& realtime);

// The offsets in use, one per key (the site's and the learned ones), in key order.
std::vector<sd::OffsetInfo> MakeOffsets(const std::vector<core::LearnedOffset>& offsets);

// The RSSI model's learned levels at 1 m: each band family's common one ("*") and the APs' own.
std::vector<sd::RssiLevelInfo> MakeRssiLevels(const core::Pipeline& pipeline);

// The posterior of one level, summed over square blocks of cells so that at most `max_cells`
// remain (blocks at the far edges may be partial); values are probability mass.
sd::PosteriorGrid DownsamplePosterior(const core::GridMap& map, std::span<const float> values,
                                      int level_index, uint32_t max_cells);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_SNAPSHOT_H_
