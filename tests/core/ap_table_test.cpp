#include "core/ap_table.h"

#include <gtest/gtest.h>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::Mac;
using testing::MakeAp;

Site TwoApSite() {
  Site site = testing::OpenSite(20, 20);
  site.aps = {MakeAp("a", 1, 1, 3, {"aa:00:00:00:00:01", "aa:00:00:00:00:02"}),
              MakeAp("b", 9, 9, 3, {"bb:00:00:00:00:01"})};
  return site;
}

TEST(ApTableTest, HoldsEveryBssidOfTheSite) {
  ApTable table(TwoApSite());
  ASSERT_EQ(table.records().size(), 3u);
  EXPECT_EQ(table.Find(Mac("aa:00:00:00:00:02"))->ap_index, 0);
  EXPECT_EQ(table.Find(Mac("bb:00:00:00:00:01"))->ap_index, 1);
  EXPECT_EQ(table.Find(Mac("cc:00:00:00:00:01")), nullptr);
}

TEST(ApTableTest, ScansSetFrequencyBandSignalAndTimeAndCountStrangers) {
  ApTable table(TwoApSite());
  ScanEvent scan;
  scan.t_s = 4.0;
  scan.bss = {{Mac("aa:00:00:00:00:01"), 5745, -61.5, "s", true, 80},
              {Mac("cc:00:00:00:00:01"), 2412, -70.0, "x", false, 20}};
  table.OnScan(scan);
  const ApRecord* record = table.Find(Mac("aa:00:00:00:00:01"));
  EXPECT_EQ(record->freq_mhz, 5745);
  EXPECT_EQ(record->sub_band, SubBand::k5gHigh);
  EXPECT_EQ(record->bw_mhz, 80);
  EXPECT_TRUE(record->ftm_responder);
  EXPECT_DOUBLE_EQ(*record->LastSeen(), 4.0);
  EXPECT_DOUBLE_EQ(record->scan_signal_dbm, -61.5);
  EXPECT_EQ(table.unknown_bssids_seen(), 1u);
  EXPECT_EQ(record->State(5.0, 10.0), ApState::kCandidate);
  EXPECT_EQ(table.Find(Mac("bb:00:00:00:00:01"))->State(5.0, 10.0), ApState::kUnusable);
}

TEST(ApTableTest, ResultsUpdateRangesStatesAndMisses) {
  ApTable table(TwoApSite());
  RangeResult result;
  result.bssid = Mac("bb:00:00:00:00:01");
  result.status = RangeStatus::kSuccess;
  result.mode = RangingMode::kOneSided;
  result.freq_mhz = 2437;
  result.dist_m = 2610.0;
  table.OnResult(result, 7.0, 2600.0);
  const ApRecord* record = table.Find(result.bssid);
  EXPECT_EQ(record->sub_band, SubBand::k2g4);  // learned from the result without a scan
  EXPECT_DOUBLE_EQ(record->last_corrected_m, 10.0);
  EXPECT_DOUBLE_EQ(*record->LastSeen(), 7.0);
  EXPECT_EQ(record->State(8.0, 10.0), ApState::kResponding);
  result.status = RangeStatus::kNoResponse;
  table.OnResult(result, 8.0, 2600.0);
  table.OnResult(result, 9.0, 2600.0);
  EXPECT_EQ(record->State(9.0, 10.0), ApState::kNotResponding);
  EXPECT_EQ(record->State(30.0, 10.0), ApState::kCandidate);
  EXPECT_DOUBLE_EQ(*record->LastSeen(), 7.0);  // silence is not being seen
  EXPECT_EQ(ApStateName(ApState::kNotResponding), "not-responding");
}

}  // namespace
}  // namespace rttloc::core
