#include "daemon/snapshot.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "core/evaluation.h"
#include "core/offset_state.h"
#include "daemon/georef.h"

namespace rttloc::daemon {

sd::PositionFix MakePositionFix(const core::Fix& fix, const core::Pipeline& pipeline,
                                uint64_t timestamp_usec, const core::TruthSource* truth) {
  sd::PositionFix out;
  out.timestamp_usec = timestamp_usec;
  out.x_m = fix.position_m.x();
  out.y_m = fix.position_m.y();
  out.z_m = fix.z_m;
  out.level = fix.level;
  out.accuracy_m = fix.accuracy_m;
  const core::Site& site = pipeline.site();
  if (site.georef) {
    const Geodetic geodetic = SiteToGeodetic(*site.georef, out.x_m, out.y_m, out.z_m);
    out.latitude_deg = geodetic.lat_deg;
    out.longitude_deg = geodetic.lon_deg;
    out.altitude_m = geodetic.alt_m;
  }
  std::set<int> aps;
  for (const core::MacAddress& bssid : fix.used) {
    if (const core::ApRecord* record = pipeline.aps().Find(bssid)) aps.insert(record->ap_index);
  }
  out.used_aps = static_cast<uint32_t>(aps.size());
  out.source_time_s = fix.t_s;
  if (truth) {
    if (std::optional<core::TruthEvent> at = truth->TruthAt(fix.t_s)) {
      out.truth = sd::TruthInfo{at->position.x(), at->position.y(), at->level,
                                core::HorizontalErrorM(fix.position_m, *at)};
    }
  }
  return out;
}

std::vector<sd::AccessPointInfo> MakeAccessPoints(const core::Pipeline& pipeline, double now_s,
                                                  double forget_s, const RealtimeOf& realtime) {
  std::vector<sd::AccessPointInfo> out;
  const core::Site& site = pipeline.site();
  const double keep_alive_s = pipeline.options().selection.keep_alive_s;
  std::map<core::OffsetKey, core::OffsetSource> sources;
  for (const core::LearnedOffset& offset : pipeline.Offsets()) sources[offset.key] = offset.source;
  for (const core::ApRecord& record : pipeline.aps().records()) {
    const std::optional<double> seen_s = record.LastSeen();
    if (!seen_s || now_s - *seen_s > forget_s) continue;
    const core::SiteAp& ap = site.aps[record.ap_index];
    sd::AccessPointInfo info;
    info.hex12 = record.bssid.ToHex12();
    info.address = record.bssid.ToString();
    info.id = ap.id;
    info.frequency_mhz = static_cast<uint32_t>(std::max(0, record.freq_mhz.value_or(0)));
    info.x_m = ap.position.x();
    info.y_m = ap.position.y();
    info.z_m = site.AbsoluteZ(ap.level, ap.position.z());
    info.level = ap.level;
    if (record.sub_band) info.band = std::string(core::SubBandName(*record.sub_band));
    if (record.offset_m) {
      info.offset_m = *record.offset_m;
      // The key of the range the offset was applied to: its OUI, sub-band and mode.
      if (record.sub_band) {
        auto it = sources.find({record.bssid.oui(), *record.sub_band, record.last_mode});
        // A two-sided key the calibrator never tracked (self-calibration off) uses its prior.
        const core::OffsetSource source =
            it != sources.end() ? it->second : core::OffsetSource::kPrior;
        info.offset_source = std::string(core::OffsetSourceName(source));
      }
    }
    info.last_seen_usec = realtime(*seen_s);
    if (record.last_success_s) info.last_range_m = record.last_corrected_m;
    info.state = std::string(core::ApStateName(record.State(now_s, keep_alive_s)));
    out.push_back(std::move(info));
  }
  return out;
}

std::vector<sd::RssiLevelInfo> MakeRssiLevels(const core::Pipeline& pipeline) {
  std::vector<sd::RssiLevelInfo> out;
  for (const core::StoredP0& p0 : core::StoreP0s(pipeline.site(), pipeline.RssiP0s())) {
    out.push_back({p0.ap, std::string(core::BandFamilyName(p0.family)), p0.p0_dbm, p0.sd_db, p0.n});
  }
  return out;
}

std::vector<sd::OffsetInfo> MakeOffsets(const std::vector<core::LearnedOffset>& offsets) {
  std::vector<sd::OffsetInfo> out;
  for (const core::LearnedOffset& offset : offsets) {
    sd::OffsetInfo info;
    info.oui = offset.key.oui.ToString();
    info.band = std::string(core::SubBandName(offset.key.band));
    info.mode = std::string(core::RangingModeName(offset.key.mode));
    info.offset_m = offset.offset_m;
    info.sd_m = offset.sd_m;
    info.n = offset.n;
    info.places = static_cast<uint32_t>(offset.places);
    info.source = std::string(core::OffsetSourceName(offset.source));
    info.mismatch = offset.mismatch;
    out.push_back(std::move(info));
  }
  return out;
}

sd::PosteriorGrid DownsamplePosterior(const core::GridMap& map, std::span<const float> values,
                                      int level_index, uint32_t max_cells) {
  const int nx = map.nx(), ny = map.ny();
  int block = 1;
  auto cells = [&](int b) {
    return static_cast<uint64_t>((nx + b - 1) / b) * static_cast<uint64_t>((ny + b - 1) / b);
  };
  while (cells(block) > std::max<uint32_t>(max_cells, 1) && block < std::max(nx, ny)) ++block;
  sd::PosteriorGrid grid;
  grid.level = map.LevelId(level_index);
  grid.origin_x_m = map.origin().x();
  grid.origin_y_m = map.origin().y();
  grid.cell_m = map.cell_m() * block;
  grid.width = static_cast<uint32_t>((nx + block - 1) / block);
  grid.height = static_cast<uint32_t>((ny + block - 1) / block);
  grid.values.assign(static_cast<size_t>(grid.width) * grid.height, 0.0);
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const size_t index = map.Index(level_index, iy, ix);
      if (index >= values.size()) continue;
      grid.values[static_cast<size_t>(iy / block) * grid.width + ix / block] += values[index];
    }
  }
  return grid;
}

}  // namespace rttloc::daemon
