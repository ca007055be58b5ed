#include "daemon/snapshot.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "tests/core/test_sites.h"

namespace rttloc::daemon {
namespace {

using core::testing::Mac;
using core::testing::MakeAp;

core::Site TwoApSite() {
  core::Site site = core::testing::OpenSite(20, 10);
  site.floors = {{0, 0.0, "ground"}, {1, 4.0, "first"}};
  site.aps = {MakeAp("a", 2, 3, 2.5, {"aa:00:00:00:00:01", "aa:00:00:00:00:11"}),
              MakeAp("b", 18, 7, 2.5, {"aa:00:00:00:00:02"})};
  site.aps[1].level = 1;
  return site;
}

uint64_t FakeRealtime(double t_s) { return 1'000'000'000 + static_cast<uint64_t>(t_s * 1e6); }

class FixedTruth : public core::TruthSource {
 public:
  std::optional<core::TruthEvent> TruthAt(double t_s) const override {
    if (t_s != 5.0) return std::nullopt;
    core::TruthEvent truth;
    truth.t_s = t_s;
    truth.position = {6.0, 4.0, 1.2};
    return truth;
  }
};

TEST(SnapshotTest, AccessPointsAreThoseSeenRecentlyWithTheirScanFacts) {
  auto pipeline = core::Pipeline::Create(TwoApSite(), core::PipelineOptions{});
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  core::ScanEvent scan;
  scan.t_s = 10.0;
  scan.bss = {core::ScanBss{Mac("aa:00:00:00:00:11"), 5180, -60.0, "x", true, 20},
              core::ScanBss{Mac("aa:00:00:00:00:02"), 2412, -70.0, "x", false, 20},
              core::ScanBss{Mac("ff:00:00:00:00:09"), 2412, -70.0, "not in site", false, 20}};
  (*pipeline)->OnScan(scan);
  const std::vector<sd::AccessPointInfo> aps =
      MakeAccessPoints(**pipeline, 20.0, 60.0, FakeRealtime);
  ASSERT_EQ(aps.size(), 2u);  // the unseen BSSID and the foreign one have no object
  const sd::AccessPointInfo& a = aps[0];
  EXPECT_EQ(a.hex12, "aa0000000011");
  EXPECT_EQ(a.address, "aa:00:00:00:00:11");
  EXPECT_EQ(a.id, "a");
  EXPECT_EQ(a.frequency_mhz, 5180u);
  EXPECT_EQ(a.band, "5g-low");
  EXPECT_EQ(a.state, "candidate");
  EXPECT_EQ(a.last_seen_usec, FakeRealtime(10.0));
  EXPECT_EQ(a.last_range_m, sd::kUnknown);
  EXPECT_EQ(a.offset_m, sd::kUnknown);
  EXPECT_DOUBLE_EQ(a.z_m, 2.5);
  const sd::AccessPointInfo& b = aps[1];
  EXPECT_EQ(b.band, "2g4");
  EXPECT_EQ(b.level, 1);
  EXPECT_DOUBLE_EQ(b.z_m, 6.5);  // absolute: floor 4 m + 2.5 m
  EXPECT_TRUE(MakeAccessPoints(**pipeline, 71.0, 60.0, FakeRealtime).empty());
}

TEST(SnapshotTest, OffsetsAndTheSourceOfAnApsOffset) {
  core::Site site = TwoApSite();
  const core::OffsetKey key{*core::ParseOui("aa:00:00"), core::SubBand::k5gLow,
                            core::RangingMode::kTwoSided};
  site.offsets = {{key, 1.5}};
  auto pipeline = core::Pipeline::Create(site, core::PipelineOptions{});
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  core::ScanEvent scan;
  scan.t_s = 10.0;
  scan.bss = {core::ScanBss{Mac("aa:00:00:00:00:11"), 5180, -60.0, "x", true, 20},
              core::ScanBss{Mac("aa:00:00:00:00:02"), 2412, -70.0, "x", true, 20}};
  (*pipeline)->OnScan(scan);
  EXPECT_EQ(MakeAccessPoints(**pipeline, 10.0, 60.0, FakeRealtime)[0].offset_source, "");
  core::RangeEvent range;
  range.t_s = 10.5;
  for (const char* bssid : {"aa:00:00:00:00:11", "aa:00:00:00:00:02"}) {
    core::RangeResult result;
    result.bssid = Mac(bssid);
    result.status = core::RangeStatus::kSuccess;
    result.mode = core::RangingMode::kTwoSided;
    result.freq_mhz = std::string(bssid).back() == '1' ? 5180 : 2412;
    result.dist_m = 5.0;
    result.attempts = result.successes = 2;
    range.results.push_back(result);
  }
  (void)(*pipeline)->OnRange(range);
  const std::vector<sd::AccessPointInfo> aps =
      MakeAccessPoints(**pipeline, 11.0, 60.0, FakeRealtime);
  ASSERT_EQ(aps.size(), 2u);
  EXPECT_DOUBLE_EQ(aps[0].offset_m, 1.5);
  EXPECT_EQ(aps[0].offset_source, "site");
  EXPECT_EQ(aps[1].offset_source, "prior");  // a two-sided key without one starts from 0 m

  const std::vector<sd::OffsetInfo> offsets = MakeOffsets((*pipeline)->Offsets());
  ASSERT_EQ(offsets.size(), 2u);
  const auto site_offset = std::find_if(offsets.begin(), offsets.end(),
                                        [](const sd::OffsetInfo& o) { return o.band == "5g-low"; });
  ASSERT_NE(site_offset, offsets.end());
  EXPECT_EQ(site_offset->oui, "aa:00:00");
  EXPECT_EQ(site_offset->mode, "two_sided");
  EXPECT_DOUBLE_EQ(site_offset->offset_m, 1.5);
  EXPECT_EQ(site_offset->source, "site");
  EXPECT_FALSE(site_offset->mismatch);
  EXPECT_EQ(site_offset->places, 0u);
}

TEST(SnapshotTest, ALearnedOffsetKeepsItsPlacesAndCounts) {
  core::LearnedOffset learned;
  learned.key = {*core::ParseOui("a0:b1:c2"), core::SubBand::k2g4, core::RangingMode::kOneSided};
  learned.offset_m = 2571.25;
  learned.sd_m = 0.75;
  learned.n = 4200;
  learned.places = 17;
  learned.source = core::OffsetSource::kLearned;
  learned.mismatch = true;
  const std::vector<sd::OffsetInfo> offsets = MakeOffsets({learned});
  ASSERT_EQ(offsets.size(), 1u);
  EXPECT_EQ(offsets[0].oui, "a0:b1:c2");
  EXPECT_EQ(offsets[0].band, "2g4");
  EXPECT_EQ(offsets[0].mode, "one_sided");
  EXPECT_DOUBLE_EQ(offsets[0].offset_m, 2571.25);
  EXPECT_DOUBLE_EQ(offsets[0].sd_m, 0.75);
  EXPECT_EQ(offsets[0].n, 4200u);
  EXPECT_EQ(offsets[0].places, 17u);
  EXPECT_EQ(offsets[0].source, "learned");
  EXPECT_TRUE(offsets[0].mismatch);
}

TEST(SnapshotTest, RssiLevelsNameTheirApAndBandFamily) {
  auto pipeline = core::Pipeline::Create(TwoApSite(), core::PipelineOptions{});
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  EXPECT_TRUE(MakeRssiLevels(**pipeline).empty());  // nothing learned yet
  (*pipeline)->RestoreRssiP0s({{-1, core::BandFamily::k5g, -41.5, 4.0, 900},
                               {1, core::BandFamily::k2g4, -33.25, 2.5, 120}});
  const std::vector<sd::RssiLevelInfo> levels = MakeRssiLevels(**pipeline);
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_EQ(levels[0].ap, "*");
  EXPECT_EQ(levels[0].band, "5GHz");
  EXPECT_DOUBLE_EQ(levels[0].p0_dbm, -41.5);
  EXPECT_EQ(levels[0].n, 900u);
  EXPECT_EQ(levels[1].ap, "b");
  EXPECT_EQ(levels[1].band, "2.4GHz");
  EXPECT_DOUBLE_EQ(levels[1].p0_dbm, -33.25);
  EXPECT_DOUBLE_EQ(levels[1].sd_db, 2.5);
  EXPECT_EQ(levels[1].n, 120u);
}

TEST(SnapshotTest, AFixCountsApsNotBssidsAndCarriesGeorefAndTruth) {
  core::Site site = TwoApSite();
  site.georef = core::Georef{42.0, -71.0, 10.0, 0.0};
  auto pipeline = core::Pipeline::Create(site, core::PipelineOptions{});
  ASSERT_TRUE(pipeline.has_value());
  core::Fix fix;
  fix.t_s = 5.0;
  fix.position_m = {6.0, 7.0};
  fix.z_m = 1.2;
  fix.accuracy_m = 1.5;
  fix.used = {Mac("aa:00:00:00:00:01"), Mac("aa:00:00:00:00:11"), Mac("aa:00:00:00:00:02")};
  FixedTruth truth;
  const sd::PositionFix out = MakePositionFix(fix, **pipeline, 123, &truth);
  EXPECT_EQ(out.timestamp_usec, 123u);
  EXPECT_EQ(out.used_aps, 2u);
  EXPECT_DOUBLE_EQ(out.x_m, 6.0);
  EXPECT_NEAR(out.latitude_deg, 42.0 + 6.0 / 111069.0, 1e-6);  // x is north at heading 0
  EXPECT_DOUBLE_EQ(out.altitude_m, 11.2);
  ASSERT_TRUE(out.source_time_s.has_value());
  EXPECT_DOUBLE_EQ(*out.source_time_s, 5.0);
  ASSERT_TRUE(out.truth.has_value());
  EXPECT_DOUBLE_EQ(out.truth->error_m, 3.0);

  fix.t_s = 6.0;  // no truth then; no georef without a georeferenced site
  const sd::PositionFix plain = MakePositionFix(fix, **pipeline, 0, &truth);
  EXPECT_FALSE(plain.truth.has_value());
  auto ungeoreferenced = core::Pipeline::Create(TwoApSite(), core::PipelineOptions{});
  ASSERT_TRUE(ungeoreferenced.has_value());
  EXPECT_EQ(MakePositionFix(fix, **ungeoreferenced, 0, nullptr).latitude_deg, sd::kUnknown);
}

TEST(SnapshotTest, DownsamplingSumsBlocksAndKeepsTheMass) {
  core::Site site = core::testing::OpenSite(5, 3.5);  // 10 x 7 cells of 0.5 m
  auto map = core::GridMap::Build(site, core::GridOptions{});
  ASSERT_TRUE(map.has_value()) << map.error().ToString();
  ASSERT_EQ(map->nx(), 10);
  ASSERT_EQ(map->ny(), 7);
  std::vector<float> values(map->cell_count());
  std::iota(values.begin(), values.end(), 0.0f);  // cell index as its value
  const sd::PosteriorGrid full = DownsamplePosterior(*map, values, 0, 1000);
  EXPECT_EQ(full.width, 10u);
  EXPECT_EQ(full.height, 7u);
  EXPECT_DOUBLE_EQ(full.cell_m, 0.5);
  EXPECT_DOUBLE_EQ(full.values[13], 13.0);

  const sd::PosteriorGrid coarse = DownsamplePosterior(*map, values, 0, 20);
  EXPECT_EQ(coarse.width, 5u);  // 2 x 2 blocks: 5 x 4 = 20 cells
  EXPECT_EQ(coarse.height, 4u);
  EXPECT_DOUBLE_EQ(coarse.cell_m, 1.0);
  EXPECT_DOUBLE_EQ(coarse.values[0], 0 + 1 + 10 + 11);
  EXPECT_DOUBLE_EQ(coarse.values[4 + 5 * 3], 68 + 69);  // the last row is half a block
  const double total = std::accumulate(coarse.values.begin(), coarse.values.end(), 0.0);
  EXPECT_DOUBLE_EQ(total, 69.0 * 70.0 / 2.0);

  const sd::PosteriorGrid one = DownsamplePosterior(*map, values, 0, 1);
  EXPECT_EQ(one.width * one.height, 1u);
}

}  // namespace
}  // namespace rttloc::daemon
