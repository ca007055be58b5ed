// The pipeline with scan levels: RSSI only (no FTM), staleness, the nearest-AP baseline.
#include <gtest/gtest.h>

#include <algorithm>

#include "core/estimate.h"
#include "core/locator.h"
#include "core/pipeline.h"
#include "core/replay_radio.h"
#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::Mac;
using testing::MakeAp;

// A 30 x 30 m floor with nine APs at 3 m on a 3 x 3 lattice.
Site NineAps() {
  Site site = testing::OpenSite(30, 30);
  for (int i = 0; i < 9; ++i) {
    char bssid[32];
    std::snprintf(bssid, sizeof bssid, "aa:00:00:00:00:%02x", i + 1);
    site.aps.push_back(
        MakeAp("ap" + std::to_string(i), 3.0 + 12.0 * (i % 3), 3.0 + 12.0 * (i / 3), 3.0, {bssid}));
  }
  return site;
}

// NineAps with its one-sided offset known (aa:00:00, 5 GHz low), for tests that range too.
Site NineApsWithOffset() {
  Site site = NineAps();
  site.offsets.push_back(
      {{*ParseOui("aa:00:00"), SubBand::k5gLow, RangingMode::kOneSided}, 2600.0});
  return site;
}

// RSSI only, the prior P0 (5 GHz) used as it is and taken as exact.
PipelineOptions RssiOnly() {
  PipelineOptions options;
  options.ftm = FtmUse::kNo;
  options.rssi.calibration.enabled = false;
  options.rssi.calibration.prior_sd_db = 0.0;
  return options;
}

// A scan at `t_s` from `device` whose levels are the model's means (P0 as the options say).
ScanEvent ScanFrom(const Site& site, const Eigen::Vector3d& device, double t_s,
                   const RssiModelParams& model) {
  ScanEvent scan;
  scan.t_s = t_s;
  for (const SiteAp& ap : site.aps) {
    ScanBss bss;
    bss.bssid = ap.bssids[0];
    bss.freq_mhz = 5180;
    bss.signal_dbm = RssiMeanDbm(model.p0_5g_dbm, model.exponent, (ap.position - device).norm());
    scan.bss.push_back(bss);
  }
  return scan;
}

// One-sided ranges at `t_s` from `device` to the first `aps` APs, offset 2600 m, at the model's
// mean.
RangeEvent OneSidedRangesFrom(const Site& site, const Eigen::Vector3d& device, double t_s,
                              size_t aps) {
  RangeEvent ranges;
  ranges.t_s = t_s;
  for (size_t i = 0; i < aps && i < site.aps.size(); ++i) {
    RangeResult result;
    result.bssid = site.aps[i].bssids[0];
    result.status = RangeStatus::kSuccess;
    result.mode = RangingMode::kOneSided;
    result.freq_mhz = 5180;
    result.dist_m =
        2600.0 + OneSidedMean(OneSidedModelParams{}, (site.aps[i].position - device).norm());
    ranges.results.push_back(result);
  }
  return ranges;
}

TEST(RssiPipelineTest, ScansAloneGiveFixesNearTheDevice) {
  const Site site = NineAps();
  const PipelineOptions options = RssiOnly();
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  const Eigen::Vector3d device(8.0, 20.0, 1.2);
  std::optional<Fix> fix;
  for (int k = 0; k < 10; ++k)
    fix = (*pipeline)->OnScan(ScanFrom(site, device, 3.0 * k, options.rssi.model));
  ASSERT_TRUE(fix.has_value());
  EXPECT_DOUBLE_EQ(fix->t_s, 27.0);
  EXPECT_LT((fix->position_m - device.head<2>()).norm(), 2.0);
  EXPECT_EQ((*pipeline)->counters().rssi_used, 90u);
  EXPECT_EQ(fix->used.size(), 9u);  // the APs whose levels went in (UsedAps on D-Bus)
  // No ranging is asked for.
  EXPECT_TRUE((*pipeline)->NextRequest(30.0, RadioCapabilities{}).targets.empty());
}

// [Ranging] Ftm=auto follows the radio: ranged when it can range, positioned from its scans when
// it cannot (a NIC without an FTM initiator), if the method can position from levels.
TEST(RssiPipelineTest, AutoRangesWhenTheRadioCanAndPositionsFromScansWhenItCannot) {
  const Site site = NineAps();
  PipelineOptions options = RssiOnly();
  options.ftm = FtmUse::kAuto;
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  EXPECT_TRUE((*pipeline)->ftm_active());  // until told otherwise
  (*pipeline)->SetRadioCanRange(false);
  EXPECT_FALSE((*pipeline)->ftm_active());
  EXPECT_TRUE((*pipeline)->OnScan(ScanFrom(site, {8, 20, 1.2}, 0.0, options.rssi.model)));
  (*pipeline)->SetRadioCanRange(true);
  EXPECT_TRUE((*pipeline)->ftm_active());
  EXPECT_FALSE((*pipeline)->OnScan(ScanFrom(site, {8, 20, 1.2}, 3.0, options.rssi.model)));

  options.method = PositionMethod::kWls;  // cannot position from levels: it keeps waiting
  auto wls = Pipeline::Create(site, options);
  ASSERT_TRUE(wls.has_value()) << wls.error().ToString();
  (*wls)->SetRadioCanRange(false);
  EXPECT_TRUE((*wls)->ftm_active());
  for (const FtmUse fixed : {FtmUse::kYes, FtmUse::kNo}) {
    options = RssiOnly();
    options.ftm = fixed;
    auto other = Pipeline::Create(site, options);
    ASSERT_TRUE(other.has_value());
    (*other)->SetRadioCanRange(fixed == FtmUse::kNo);
    EXPECT_EQ((*other)->ftm_active(), fixed == FtmUse::kYes);
  }
}

// Through the Locator, which tells the pipeline what the radio can: a recording of scans alone
// gives fixes under auto, and none under yes.
TEST(RssiPipelineTest, AutoGivesARadioWithoutRangesFixesFromItsScans) {
  const Site site = NineAps();
  const Eigen::Vector3d device(8.0, 20.0, 1.2);
  Replay replay;
  for (int k = 0; k < 10; ++k) {
    replay.scans.push_back(ScanFrom(site, device, 3.0 * k, RssiModelParams{}));
  }
  for (const FtmUse use : {FtmUse::kAuto, FtmUse::kYes}) {
    PipelineOptions options = RssiOnly();
    options.ftm = use;
    auto pipeline = Pipeline::Create(site, options);
    ASSERT_TRUE(pipeline.has_value());
    ReplayRadio radio(replay);
    Locator locator(**pipeline, radio, LocatorOptions{});
    std::vector<Fix> fixes;
    for (int i = 0; i < 500; ++i) {
      const std::optional<double> wakeup = locator.NextWakeup();
      if (!wakeup) break;
      for (Fix& fix : locator.Advance(*wakeup).fixes) fixes.push_back(std::move(fix));
    }
    EXPECT_EQ((*pipeline)->ftm_active(), use == FtmUse::kYes);
    if (use == FtmUse::kYes) {
      EXPECT_TRUE(fixes.empty());
      continue;
    }
    ASSERT_GE(fixes.size(), 9u);
    EXPECT_LT((fixes.back().position_m - device.head<2>()).norm(), 2.0);
  }
}

// Levels are tempered by [Rssi] AloneEvidenceExponent when they are all there is, and as one-sided
// ranges are ([Model] EvidenceExponent) beside usable ranges.
TEST(RssiPipelineTest, LevelsAloneHaveTheirOwnExponent) {
  const Site site = NineApsWithOffset();
  const Eigen::Vector3d device(8.0, 20.0, 1.2);
  auto accuracy_m = [&](FtmUse ftm, double alone_exponent) {
    PipelineOptions options = RssiOnly();
    options.ftm = ftm;
    options.rssi.use = RssiUse::kAll;
    options.rssi.alone_evidence_exponent = alone_exponent;
    auto pipeline = Pipeline::Create(site, options);
    EXPECT_TRUE(pipeline.has_value());
    if (ftm == FtmUse::kYes) {
      EXPECT_TRUE((*pipeline)->OnRange(OneSidedRangesFrom(site, device, 0.0, 3)));
    }
    std::optional<Fix> fix = (*pipeline)->OnScan(ScanFrom(site, device, 0.1, options.rssi.model));
    if (ftm == FtmUse::kYes) {
      RangeEvent empty;
      empty.t_s = 0.25;
      fix = (*pipeline)->OnRange(empty);
    }
    EXPECT_EQ((*pipeline)->levels_alone(), ftm == FtmUse::kNo);
    EXPECT_TRUE(fix.has_value());
    return fix ? fix->accuracy_m : 0.0;
  };
  // Untempered evidence gives a sharper posterior.
  EXPECT_LT(accuracy_m(FtmUse::kNo, 1.0), 0.8 * accuracy_m(FtmUse::kNo, 0.3));
  EXPECT_DOUBLE_EQ(accuracy_m(FtmUse::kYes, 1.0), accuracy_m(FtmUse::kYes, 0.3));
}

// Ranging, but no range usable for [Rssi] AnsweredWithinSec (no AP answers): the levels are all the
// evidence, and are taken as they are without FTM (exponent, radius).
TEST(RssiPipelineTest, WhenNothingAnswersTheLevelsAreAlone) {
  const Site site = NineApsWithOffset();
  PipelineOptions options = RssiOnly();
  options.ftm = FtmUse::kYes;
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  const Eigen::Vector3d device(8.0, 20.0, 1.2);
  auto unanswered = [&](double t_s) {
    RangeEvent ranges = OneSidedRangesFrom(site, device, t_s, site.aps.size());
    for (RangeResult& result : ranges.results) result.status = RangeStatus::kNoResponse;
    return ranges;
  };
  ASSERT_TRUE((*pipeline)->OnRange(OneSidedRangesFrom(site, device, 0.0, 3)));
  EXPECT_FALSE((*pipeline)->levels_alone());
  EXPECT_FALSE((*pipeline)->OnScan(ScanFrom(site, device, 5.0, options.rssi.model)));
  ASSERT_TRUE((*pipeline)->OnRange(unanswered(5.25)));  // 5.25 s since the last usable range
  EXPECT_FALSE((*pipeline)->levels_alone());
  EXPECT_FALSE((*pipeline)->OnScan(ScanFrom(site, device, 12.0, options.rssi.model)));
  const std::optional<Fix> alone = (*pipeline)->OnRange(unanswered(12.25));  // 12.25 s
  ASSERT_TRUE(alone.has_value());
  EXPECT_TRUE((*pipeline)->levels_alone());

  // Its radius is at least what one scan's levels give from nothing, as without FTM.
  PipelineOptions without = RssiOnly();
  auto scans_only = Pipeline::Create(site, without);
  ASSERT_TRUE(scans_only.has_value());
  const std::optional<Fix> one_scan =
      (*scans_only)->OnScan(ScanFrom(site, device, 0.0, without.rssi.model));
  ASSERT_TRUE(one_scan.has_value());
  EXPECT_GE(alone->accuracy_m, one_scan->accuracy_m - 1e-9);

  ASSERT_TRUE((*pipeline)->OnRange(OneSidedRangesFrom(site, device, 13.0, 3)));
  EXPECT_FALSE((*pipeline)->levels_alone());
}

// From levels alone, scans repeated at one place cannot average out its shadowing: the posterior
// narrows with each scan, but the radius stays at what one scan's levels give.
TEST(RssiPipelineTest, LevelsAloneKeepOneScansRadius) {
  const Site site = NineAps();
  const PipelineOptions options = RssiOnly();
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  const Eigen::Vector3d device(8.0, 20.0, 1.2);
  const std::optional<Fix> first =
      (*pipeline)->OnScan(ScanFrom(site, device, 0.0, options.rssi.model));
  ASSERT_TRUE(first.has_value());
  std::optional<Fix> last;
  for (int k = 1; k < 10; ++k) {
    last = (*pipeline)->OnScan(ScanFrom(site, device, 3.0 * k, options.rssi.model));
  }
  ASSERT_TRUE(last.has_value());
  Estimator estimator;
  const double posterior_m = estimator.Compute((*pipeline)->posterior()).accuracy_m;
  EXPECT_LT(posterior_m, 0.8 * first->accuracy_m);
  EXPECT_NEAR(last->accuracy_m, first->accuracy_m, 1e-3 * first->accuracy_m);
  EXPECT_LT((last->position_m - device.head<2>()).norm(), 2.0);
}

TEST(RssiPipelineTest, WithFtmScansWaitForTheNextEpoch) {
  const Site site = NineAps();
  PipelineOptions options = RssiOnly();
  options.ftm = FtmUse::kYes;
  options.rssi.use = RssiUse::kAll;
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value());
  EXPECT_FALSE((*pipeline)->OnScan(ScanFrom(site, {8, 20, 1.2}, 0.0, options.rssi.model)));
  RangeEvent empty;
  empty.t_s = 0.25;
  const auto fix = (*pipeline)->OnRange(empty);
  ASSERT_TRUE(fix.has_value());  // from the scan's levels alone
  EXPECT_EQ((*pipeline)->counters().rssi_used, 9u);
  empty.t_s = 0.5;
  EXPECT_FALSE((*pipeline)->OnRange(empty).has_value());  // each level is used once
  EXPECT_EQ((*pipeline)->counters().rssi_used, 9u);
}

// Under `unanswered`, an AP's level stays out while its FTM answers are usable; a one-sided answer
// whose offset is still unknown (its key initialising) is not usable, so the level goes in.
TEST(RssiPipelineTest, AnAnswerWithoutAnOffsetDoesNotKeepTheLevelOut) {
  for (const bool offset_known : {false, true}) {
    const Site site = offset_known ? NineApsWithOffset() : NineAps();
    PipelineOptions options = RssiOnly();
    options.ftm = FtmUse::kYes;
    options.rssi.use = RssiUse::kUnanswered;
    options.self_calibration.enabled = false;  // the unknown offsets stay unknown
    auto pipeline = Pipeline::Create(site, options);
    ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
    const Eigen::Vector3d device(8, 20, 1.2);
    EXPECT_FALSE((*pipeline)->OnScan(ScanFrom(site, device, 0.0, options.rssi.model)));
    const RangeEvent ranges = OneSidedRangesFrom(site, device, 0.25, site.aps.size());
    const auto fix = (*pipeline)->OnRange(ranges);
    ASSERT_TRUE(fix.has_value()) << offset_known;
    EXPECT_EQ((*pipeline)->counters().used, offset_known ? 9u : 0u);
    EXPECT_EQ((*pipeline)->counters().rssi_used, offset_known ? 0u : 9u);
  }
}

// Under `all`, an AP whose range and level both went in is listed once in the fix's `used`.
TEST(RssiPipelineTest, UnderAllAnApWithARangeAndALevelIsUsedOnce) {
  const Site site = NineApsWithOffset();
  PipelineOptions options = RssiOnly();
  options.ftm = FtmUse::kYes;
  options.rssi.use = RssiUse::kAll;
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  const Eigen::Vector3d device(8, 20, 1.2);
  EXPECT_FALSE((*pipeline)->OnScan(ScanFrom(site, device, 0.0, options.rssi.model)));
  const RangeEvent ranges = OneSidedRangesFrom(site, device, 0.25, 3);
  const auto fix = (*pipeline)->OnRange(ranges);
  ASSERT_TRUE(fix.has_value());
  EXPECT_EQ((*pipeline)->counters().used, 3u);
  EXPECT_EQ((*pipeline)->counters().rssi_used, 9u);
  EXPECT_EQ(fix->used.size(), 9u);
  for (const SiteAp& ap : site.aps) {
    EXPECT_EQ(std::count(fix->used.begin(), fix->used.end(), ap.bssids[0]), 1) << ap.id;
  }
}

TEST(RssiPipelineTest, StaleAndRepeatedLevelsAreNotUsed) {
  const Site site = NineAps();
  const PipelineOptions options = RssiOnly();
  auto pipeline = Pipeline::Create(site, options);
  ScanEvent scan = ScanFrom(site, {8, 20, 1.2}, 10.0, options.rssi.model);
  scan.seen_s.assign(scan.bss.size(), 9.0);
  scan.seen_s[0] = 1.0;  // heard 9 s ago: older than MaxAgeSec (5 s)
  const auto fix = (*pipeline)->OnScan(scan);
  ASSERT_TRUE(fix.has_value());
  EXPECT_EQ((*pipeline)->counters().rssi_used, 8u);
  EXPECT_EQ((*pipeline)->counters().rssi_stale, 1u);
  EXPECT_EQ(fix->used.size(), 8u);
  EXPECT_EQ(std::count(fix->used.begin(), fix->used.end(), scan.bss[0].bssid), 0);
  // The next scan reports the same cached entries (same last-seen time) and one fresh one.
  scan.t_s = 13.0;
  scan.seen_s.assign(scan.bss.size(), 9.0);
  scan.seen_s[0] = 1.0;
  scan.seen_s[4] = 12.5;
  ASSERT_TRUE((*pipeline)->OnScan(scan).has_value());
  EXPECT_EQ((*pipeline)->counters().rssi_used, 9u);
  EXPECT_EQ((*pipeline)->counters().rssi_stale, 9u);
}

TEST(RssiPipelineTest, BssidsOfOneRadioGiveOneLevel) {
  Site site = NineAps();
  site.aps[0].bssids.push_back(Mac("aa:00:00:00:01:01"));
  const PipelineOptions options = RssiOnly();
  auto pipeline = Pipeline::Create(site, options);
  ScanEvent scan = ScanFrom(site, {8, 20, 1.2}, 0.0, options.rssi.model);
  ScanBss twin = scan.bss[0];
  twin.bssid = site.aps[0].bssids[1];
  scan.bss.push_back(twin);
  ASSERT_TRUE((*pipeline)->OnScan(scan).has_value());
  EXPECT_EQ((*pipeline)->counters().rssi_used, 9u);
}

TEST(RssiPipelineTest, NearestIsTheLoudestRecentAp) {
  const Site site = NineAps();
  PipelineOptions options = RssiOnly();
  options.method = PositionMethod::kNearest;
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value());
  const auto fix = (*pipeline)->OnScan(ScanFrom(site, {26, 13, 1.2}, 0.0, options.rssi.model));
  ASSERT_TRUE(fix.has_value());
  EXPECT_EQ(fix->position_m, Eigen::Vector2d(27.0, 15.0));                 // ap5
  EXPECT_DOUBLE_EQ(fix->accuracy_m, 6.0);                                  // half the AP spacing
  EXPECT_FALSE((*pipeline)->OnScan(ScanEvent{20.0, {}, {}}).has_value());  // all too old
}

TEST(RssiPipelineTest, OptionsWithoutFtmNeedAScanMethod) {
  PipelineOptions options = RssiOnly();
  options.method = PositionMethod::kWls;
  EXPECT_FALSE(options.Validate().has_value());
  options.method = PositionMethod::kGrid;
  options.rssi.use = RssiUse::kOff;
  EXPECT_FALSE(options.Validate().has_value());
  options.rssi.use = RssiUse::kUnanswered;
  EXPECT_TRUE(options.Validate().has_value());
}

TEST(RssiPipelineTest, LocatorRunsAScanOnlyReplayToItsEnd) {
  const Site site = NineAps();
  const PipelineOptions options = RssiOnly();
  Replay replay;
  for (int k = 0; k < 5; ++k) {
    replay.scans.push_back(ScanFrom(site, {8, 20, 1.2}, 3.0 * k, options.rssi.model));
  }
  RangeEvent unused;  // a recorded range the RSSI-only host never asks for
  unused.t_s = 1.0;
  replay.ranges.push_back(unused);
  auto pipeline = Pipeline::Create(site, options);
  ReplayRadio radio(std::move(replay));
  Locator locator(**pipeline, radio, LocatorOptions{});
  size_t fixes = 0;
  for (int guard = 0; guard < 1000; ++guard) {
    const auto wakeup = locator.NextWakeup();
    if (!wakeup) break;
    fixes += locator.Advance(*wakeup).fixes.size();
  }
  EXPECT_FALSE(locator.NextWakeup().has_value());
  EXPECT_EQ(fixes, 5u);
}

}  // namespace
}  // namespace rttloc::core
