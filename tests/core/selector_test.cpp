#include "core/selector.h"

#include <gtest/gtest.h>

#include <map>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::Mac;
using testing::MakeAp;

ApRecord Heard(const char* bssid, int ap_index, int freq_mhz, double last_scan_s) {
  ApRecord record;
  record.bssid = Mac(bssid);
  record.ap_index = ap_index;
  record.freq_mhz = freq_mhz;
  record.sub_band = SubBandFromFrequency(freq_mhz);
  record.last_scan_s = last_scan_s;
  return record;
}

SelectionContext At(double now_s) {
  SelectionContext context;
  context.now_s = now_s;
  return context;
}

TEST(SelectorTest, ExcludesWhatCannotBeRanged) {
  SelectionOptions options;
  options.keep_alive_s = 10.0;
  ApRecord never;
  never.bssid = Mac("00:00:00:00:00:01");
  EXPECT_EQ(ExcludeReason(never, At(5.0), options), Exclusion::kNeverHeard);
  EXPECT_EQ(ExcludeReason(Heard("00:00:00:00:00:02", 0, 5180, 0.0), At(10.5), options),
            Exclusion::kExpired);
  EXPECT_EQ(ExcludeReason(Heard("00:00:00:00:00:02", 0, 5180, 0.0), At(10.0), options),
            std::nullopt);  // the keep-alive window is inclusive
  EXPECT_EQ(ExcludeReason(Heard("00:00:00:00:00:03", 0, 5300, 1.0), At(2.0), options),
            Exclusion::kDfs);
  SelectionContext dfs_capable = At(2.0);
  dfs_capable.capabilities.can_range_dfs = true;
  EXPECT_EQ(ExcludeReason(Heard("00:00:00:00:00:03", 0, 5300, 1.0), dfs_capable, options),
            std::nullopt);
  ApRecord odd = Heard("00:00:00:00:00:04", 0, 900, 1.0);
  EXPECT_EQ(ExcludeReason(odd, At(2.0), options), Exclusion::kNoBand);
  SelectionContext no_modes = At(2.0);
  no_modes.capabilities.one_sided = no_modes.capabilities.two_sided = false;
  EXPECT_EQ(ExcludeReason(Heard("00:00:00:00:00:05", 0, 2412, 1.0), no_modes, options),
            Exclusion::kNoMode);
}

TEST(SelectorTest, AnApOutOfScansStaysACandidateWhileItAnswers) {
  SelectionOptions options;
  ApRecord record = Heard("00:00:00:00:00:02", 0, 5180, 0.0);
  record.last_success_s = 15.0;  // heard while ranging
  EXPECT_EQ(ExcludeReason(record, At(20.0), options), std::nullopt);
}

TEST(SelectorTest, ModeFollowsWhatTheApAndTheRadioCanDo) {
  RadioCapabilities both;
  ApRecord legacy = Heard("00:00:00:00:00:01", 0, 5180, 0.0);
  EXPECT_EQ(ChooseMode(legacy, both), RangingMode::kOneSided);
  ApRecord advertising = legacy;
  advertising.ftm_responder = true;
  EXPECT_EQ(ChooseMode(advertising, both), RangingMode::kTwoSided);
  ApRecord answered = legacy;
  answered.two_sided_answered = true;
  EXPECT_EQ(ChooseMode(answered, both), RangingMode::kTwoSided);
  RadioCapabilities two_only;
  two_only.one_sided = false;
  EXPECT_EQ(ChooseMode(legacy, two_only), RangingMode::kTwoSided);  // many answer unadvertised
  RadioCapabilities one_only;
  one_only.two_sided = false;
  EXPECT_EQ(ChooseMode(advertising, one_only), RangingMode::kOneSided);
}

TEST(SelectorTest, KeepsOneBssidPerApAndBandFamily) {
  std::vector<ApRecord> records = {
      Heard("00:00:00:00:00:01", 0, 5180, 1.0), Heard("00:00:00:00:00:02", 0, 5180, 2.0),
      Heard("00:00:00:00:00:03", 0, 2437, 1.0), Heard("00:00:00:00:00:04", 1, 5745, 1.0),
      Heard("00:00:00:00:00:05", 1, 5200, 1.0)};
  records[0].last_success_s = 0.5;  // answered before: preferred over the more recently seen
  std::vector<const ApRecord*> pointers;
  for (const ApRecord& record : records) pointers.push_back(&record);
  const auto kept = KeepOnePerApAndBand(pointers);
  ASSERT_EQ(kept.size(), 3u);  // AP0 5 GHz, AP0 2.4 GHz, AP1 5 GHz (5745 and 5200 are one family)
  EXPECT_EQ(kept[0]->bssid, Mac("00:00:00:00:00:03"));  // (0, 2.4 GHz) sorts first
  EXPECT_EQ(kept[1]->bssid, Mac("00:00:00:00:00:01"));
  EXPECT_EQ(kept[2]->bssid, Mac("00:00:00:00:00:04"));  // same seen time: the lower address
}

TEST(SelectorTest, RanksByStrategy) {
  const std::vector<SiteAp> aps = {MakeAp("a", 0, 0, 3, {"00:00:00:00:00:01"}),
                                   MakeAp("b", 10, 0, 3, {"00:00:00:00:00:02"}),
                                   MakeAp("c", 20, 0, 3, {"00:00:00:00:00:03"})};
  std::vector<ApRecord> records = {Heard("00:00:00:00:00:01", 0, 5180, 3.0),
                                   Heard("00:00:00:00:00:02", 1, 5180, 1.0),
                                   Heard("00:00:00:00:00:03", 2, 5180, 2.0)};
  records[0].scan_signal_dbm = -80;
  records[1].scan_signal_dbm = -50;
  records[2].scan_signal_dbm = -65;
  auto order = [&](SelectionStrategy strategy, SelectionContext context) {
    std::vector<const ApRecord*> pointers = {&records[0], &records[1], &records[2]};
    RankCandidates(pointers, strategy, context, aps);
    std::string ids;
    for (const ApRecord* record : pointers) ids += aps[record->ap_index].id;
    return ids;
  };
  EXPECT_EQ(order(SelectionStrategy::kLastSeen, At(4.0)), "acb");
  EXPECT_EQ(order(SelectionStrategy::kRssi, At(4.0)), "bca");
  SelectionContext near_c = At(4.0);
  near_c.position_m = Eigen::Vector2d(18.0, 1.0);
  EXPECT_EQ(order(SelectionStrategy::kDistance, near_c), "cba");
}

TEST(SelectorTest, TiesGoToTheBssidRequestedLongestAgo) {
  const std::vector<SiteAp> aps = {MakeAp("a", 0, 0, 3, {"00:00:00:00:00:01"}),
                                   MakeAp("b", 10, 0, 3, {"00:00:00:00:00:02"})};
  std::vector<ApRecord> records = {Heard("00:00:00:00:00:01", 0, 5180, 3.0),
                                   Heard("00:00:00:00:00:02", 1, 5180, 3.0)};
  records[0].last_request_s = 3.5;
  std::vector<const ApRecord*> pointers = {&records[0], &records[1]};
  RankCandidates(pointers, SelectionStrategy::kLastSeen, At(4.0), aps);
  EXPECT_EQ(pointers[0]->bssid, Mac("00:00:00:00:00:02"));
}

TEST(SelectorTest, SelectTargetsAppliesEveryRuleAndTheLimit) {
  Site site = testing::OpenSite(50, 50);
  for (int i = 0; i < 8; ++i) {
    char five[18], two[18];
    std::snprintf(five, sizeof(five), "00:00:00:00:05:%02x", i);
    std::snprintf(two, sizeof(two), "00:00:00:00:02:%02x", i);
    site.aps.push_back(MakeAp("ap" + std::to_string(i), 5.0 * i, 5, 3, {five, two}));
  }
  ApTable table(site);
  ScanEvent scan;
  scan.t_s = 1.0;
  for (int i = 0; i < 8; ++i) {
    ScanBss five, two;
    five.bssid = site.aps[i].bssids[0];
    five.freq_mhz = i == 0 ? 5300 : 5180;  // ap0's 5 GHz is on DFS
    two.bssid = site.aps[i].bssids[1];
    two.freq_mhz = 2437;
    scan.bss = {five, two};
    table.OnScan(scan);
  }
  SelectionOptions options;
  options.max_targets = 10;
  SelectionContext context = At(2.0);
  context.capabilities.max_peers = 12;
  const Selection selection = SelectTargets(table, site.aps, context, options);
  EXPECT_EQ(selection.targets.size(), 10u);  // 15 candidates, limited to 10
  ASSERT_EQ(selection.excluded.size(), 1u);
  EXPECT_EQ(selection.excluded[0].second, Exclusion::kDfs);
  context.capabilities.max_peers = 4;
  EXPECT_EQ(SelectTargets(table, site.aps, context, options).targets.size(), 4u);
  for (const RangeTarget& target : selection.targets) {
    EXPECT_EQ(target.mode, RangingMode::kOneSided);
    EXPECT_NE(target.freq_mhz, 5300);
  }
}

TEST(SelectorTest, StrategyNamesParse) {
  EXPECT_EQ(*ParseSelectionStrategy("distance"), SelectionStrategy::kDistance);
  EXPECT_FALSE(ParseSelectionStrategy("random").has_value());
}

}  // namespace
}  // namespace rttloc::core

namespace rttloc::core {
namespace {

TEST(SelectorTest, LastSeenRotatesThroughTheApsOfTheLatestScan) {
  Site site = testing::OpenSite(50, 50);
  for (int i = 0; i < 6; ++i) {
    char bssid[18];
    std::snprintf(bssid, sizeof(bssid), "00:00:00:00:00:%02x", i + 1);
    site.aps.push_back(testing::MakeAp("ap" + std::to_string(i), 5.0 * i, 5, 3, {bssid}));
  }
  ApTable table(site);
  ScanEvent scan;
  scan.t_s = 0.0;
  for (const SiteAp& ap : site.aps) scan.bss.push_back({ap.bssids[0], 5180, -60, "", false, 20});
  table.OnScan(scan);
  SelectionOptions options;
  options.max_targets = 2;
  std::map<MacAddress, int> times_picked;
  for (int request = 0; request < 6; ++request) {
    SelectionContext context;
    context.now_s = 0.25 * (request + 1);
    const Selection selection = SelectTargets(table, site.aps, context, options);
    RangeRequest ranged;
    ranged.targets = selection.targets;
    table.OnRequest(ranged, context.now_s);
    for (const RangeTarget& target : selection.targets) {
      ++times_picked[target.bssid];
      RangeResult answer;  // every target answers: answering must not keep it in front
      answer.bssid = target.bssid;
      answer.status = RangeStatus::kSuccess;
      answer.mode = RangingMode::kOneSided;
      answer.freq_mhz = 5180;
      table.OnResult(answer, context.now_s, std::nullopt);
    }
  }
  ASSERT_EQ(times_picked.size(), 6u);
  for (const auto& [bssid, count] : times_picked) EXPECT_EQ(count, 2) << bssid.ToString();
}

}  // namespace
}  // namespace rttloc::core
