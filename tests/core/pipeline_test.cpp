#include "core/pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::Mac;
using testing::MakeAp;

Site SquareSite() {
  Site site = testing::OpenSite(20, 20);
  site.aps = {MakeAp("a", 0, 0, 2.5, {"aa:00:00:00:00:01"}),
              MakeAp("b", 20, 0, 2.5, {"aa:00:00:00:00:02"}),
              MakeAp("c", 20, 20, 2.5, {"aa:00:00:00:00:03"}),
              MakeAp("d", 0, 20, 2.5, {"aa:00:00:00:00:04"})};
  return site;
}

// Ranges at `ratio` times the true distance, or at the one-sided model's mean when ratio is 0.
RangeEvent RangesFrom(const Site& site, const Eigen::Vector3d& device, double t_s, RangingMode mode,
                      double ratio, double offset_m) {
  RangeEvent event;
  event.t_s = t_s;
  for (const SiteAp& ap : site.aps) {
    RangeResult result;
    result.bssid = ap.bssids[0];
    result.status = RangeStatus::kSuccess;
    result.mode = mode;
    result.freq_mhz = 5180;
    const double distance = (ap.position - device).norm();
    result.dist_m =
        offset_m + (ratio > 0 ? ratio * distance : OneSidedMean(OneSidedModelParams{}, distance));
    event.results.push_back(result);
  }
  return event;
}

TEST(PipelineTest, TwoSidedRangesFromAStillDeviceConvergeOnIt) {
  const Site site = SquareSite();
  auto pipeline = Pipeline::Create(site, PipelineOptions{});
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  const Eigen::Vector3d device(7.0, 12.0, 1.2);
  std::optional<Fix> fix;
  for (int k = 0; k < 20; ++k) {
    fix = (*pipeline)->OnRange(RangesFrom(site, device, 0.25 * k, RangingMode::kTwoSided, 1.07, 0));
  }
  ASSERT_TRUE(fix.has_value());
  EXPECT_DOUBLE_EQ(fix->t_s, 4.75);
  EXPECT_LT((fix->position_m - device.head<2>()).norm(), 0.5);
  // Tempered likelihoods (EvidenceExponent) keep the posterior wider than perfect ranges deserve.
  EXPECT_LT(fix->accuracy_m, 3.0);
  EXPECT_EQ(fix->used.size(), 4u);
  EXPECT_EQ((*pipeline)->counters().used, 80u);
}

TEST(PipelineTest, OneSidedRangesNeedAnOffsetAndUseTheSitesOffsets) {
  Site site = SquareSite();
  const Eigen::Vector3d device(14.0, 5.0, 1.2);
  {
    auto pipeline = Pipeline::Create(site, PipelineOptions{});
    auto fix =
        (*pipeline)->OnRange(RangesFrom(site, device, 0.0, RangingMode::kOneSided, 0.0, 2600));
    EXPECT_FALSE(fix.has_value());
    EXPECT_EQ((*pipeline)->counters().no_offset, 4u);
  }
  site.offsets.push_back(
      {{*ParseOui("aa:00:00"), SubBand::k5gLow, RangingMode::kOneSided}, 2600.0});
  auto pipeline = Pipeline::Create(site, PipelineOptions{});
  std::optional<Fix> fix;
  for (int k = 0; k < 40; ++k) {
    fix =
        (*pipeline)->OnRange(RangesFrom(site, device, 0.25 * k, RangingMode::kOneSided, 0.0, 2600));
  }
  ASSERT_TRUE(fix.has_value());
  EXPECT_EQ((*pipeline)->counters().no_offset, 0u);
  EXPECT_LT((fix->position_m - device.head<2>()).norm(), 1.0);
  EXPECT_DOUBLE_EQ(*(*pipeline)->OffsetFor(Mac("aa:00:00:00:00:09"), 5200, RangingMode::kOneSided),
                   2600.0);
  EXPECT_FALSE((*pipeline)->OffsetFor(Mac("aa:00:00:00:00:09"), 2412, RangingMode::kOneSided));
  EXPECT_DOUBLE_EQ(*(*pipeline)->OffsetFor(Mac("bb:00:00:00:00:09"), 2412, RangingMode::kTwoSided),
                   0.0);
}

TEST(PipelineTest, FailuresAndStrangersAreCountedNotUsed) {
  const Site site = SquareSite();
  auto pipeline = Pipeline::Create(site, PipelineOptions{});
  RangeEvent event;
  event.t_s = 1.0;
  RangeResult silent;
  silent.bssid = Mac("aa:00:00:00:00:01");
  silent.status = RangeStatus::kNoResponse;
  RangeResult stranger = silent;
  stranger.bssid = Mac("cc:00:00:00:00:01");
  stranger.status = RangeStatus::kSuccess;
  stranger.dist_m = 5.0;
  event.results = {silent, stranger};
  EXPECT_FALSE((*pipeline)->OnRange(event).has_value());
  EXPECT_EQ((*pipeline)->counters().failures, 1u);
  EXPECT_EQ((*pipeline)->counters().not_in_site, 1u);
}

TEST(PipelineTest, RequestsGoToHeardApsOnly) {
  const Site site = SquareSite();
  auto pipeline = Pipeline::Create(site, PipelineOptions{});
  RadioCapabilities capabilities;
  EXPECT_TRUE((*pipeline)->NextRequest(0.0, capabilities).targets.empty());
  ScanEvent scan;
  scan.t_s = 0.5;
  scan.bss = {{Mac("aa:00:00:00:00:03"), 5180, -55.0, "", true, 80}};
  (*pipeline)->OnScan(scan);
  const RangeRequest request = (*pipeline)->NextRequest(1.0, capabilities);
  ASSERT_EQ(request.targets.size(), 1u);
  EXPECT_EQ(request.targets[0].mode, RangingMode::kTwoSided);
  EXPECT_EQ(request.burst_size, 2);
}

// The fix after `epochs` quarter-second epochs of `mode` ranges from a still device.
Fix StillFix(const Site& site, const PipelineOptions& options, RangingMode mode, double ratio,
             double offset_m, int epochs) {
  auto pipeline = Pipeline::Create(site, options);
  EXPECT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  const Eigen::Vector3d device(7.0, 12.0, 1.2);
  std::optional<Fix> fix;
  for (int k = 0; k < epochs; ++k) {
    fix = (*pipeline)->OnRange(RangesFrom(site, device, 0.25 * k, mode, ratio, offset_m));
  }
  EXPECT_TRUE(fix.has_value());
  return fix.value_or(Fix{});
}

TEST(PipelineTest, EachModeIsTemperedByItsOwnExponent) {
  Site site = SquareSite();
  site.offsets.push_back(
      {{*ParseOui("aa:00:00"), SubBand::k5gLow, RangingMode::kOneSided}, 2600.0});
  PipelineOptions trusting;
  trusting.two_sided_evidence_exponent = 1.0;
  PipelineOptions tempered;
  tempered.two_sided_evidence_exponent = 0.1;
  // Two-sided evidence taken at full weight narrows the posterior.
  const double trusting_m = StillFix(site, trusting, RangingMode::kTwoSided, 1.07, 0, 8).accuracy_m;
  const double tempered_m = StillFix(site, tempered, RangingMode::kTwoSided, 1.07, 0, 8).accuracy_m;
  EXPECT_LT(trusting_m, 0.8 * tempered_m);
  // One-sided ranges follow EvidenceExponent alone.
  const Fix one_trusting = StillFix(site, trusting, RangingMode::kOneSided, 0.0, 2600, 8);
  const Fix one_tempered = StillFix(site, tempered, RangingMode::kOneSided, 0.0, 2600, 8);
  EXPECT_DOUBLE_EQ(one_trusting.accuracy_m, one_tempered.accuracy_m);
  EXPECT_EQ(one_trusting.position_m, one_tempered.position_m);
  tempered.evidence_exponent = 1.0;
  EXPECT_NE(StillFix(site, tempered, RangingMode::kOneSided, 0.0, 2600, 8).accuracy_m,
            one_tempered.accuracy_m);
}

TEST(PipelineTest, ADeviceStandingStillGetsTheRadiusOfTheStillModel) {
  Site site = SquareSite();
  site.offsets.push_back(
      {{*ParseOui("aa:00:00"), SubBand::k5gLow, RangingMode::kOneSided}, 2600.0});
  PipelineOptions options;
  options.motion.speed_window_s = 2.0;  // still after 1 s of ranges from one place
  PipelineOptions same = options;
  same.still_evidence_exponent = same.evidence_exponent;
  // Four epochs (under 1 s): the speed is not adapted yet, so the radius is the walk's.
  EXPECT_DOUBLE_EQ(StillFix(site, options, RangingMode::kOneSided, 0.0, 2600, 4).accuracy_m,
                   StillFix(site, same, RangingMode::kOneSided, 0.0, 2600, 4).accuracy_m);
  // Forty epochs from one place: the walk is at its floor, and the still model's weaker exponent
  // keeps the radius wider than as many ranges along a walk would make it. The position is the
  // walk's posterior's all the same.
  const Fix still = StillFix(site, options, RangingMode::kOneSided, 0.0, 2600, 40);
  const Fix same_still = StillFix(site, same, RangingMode::kOneSided, 0.0, 2600, 40);
  EXPECT_GT(still.accuracy_m, 1.3 * same_still.accuracy_m);
  EXPECT_EQ(still.position_m, same_still.position_m);
  // Once the device walks away, the still model is dropped and the radius is the walk's again.
  {
    auto stopping = Pipeline::Create(site, options);
    auto walking = Pipeline::Create(site, same);
    ASSERT_TRUE(stopping.has_value() && walking.has_value());
    // 10 s standing, then 10 s walking at 1 m/s along x.
    const auto device = [](int k) {
      return Eigen::Vector3d(7.0 + 0.25 * std::max(0, k - 40), 12.0, 1.2);
    };
    std::optional<Fix> stopped;
    std::optional<Fix> walked;
    for (int k = 0; k < 80; ++k) {
      const RangeEvent event =
          RangesFrom(site, device(k), 0.25 * k, RangingMode::kOneSided, 0.0, 2600);
      stopped = (*stopping)->OnRange(event);
      walked = (*walking)->OnRange(event);
      ASSERT_TRUE(stopped.has_value() && walked.has_value());
      if (k == 39) {
        EXPECT_GT(stopped->accuracy_m, 1.3 * walked->accuracy_m);
      }
    }
    EXPECT_DOUBLE_EQ(stopped->accuracy_m, walked->accuracy_m);
    EXPECT_LT((stopped->position_m - device(79).head<2>()).norm(), 2.0);
  }
  // Two-sided ranges keep their own exponent; nothing stands still without the adaptive speed.
  EXPECT_DOUBLE_EQ(StillFix(site, options, RangingMode::kTwoSided, 1.07, 0, 40).accuracy_m,
                   StillFix(site, same, RangingMode::kTwoSided, 1.07, 0, 40).accuracy_m);
  // ... unless they have a still exponent of their own (a kiosk): then theirs is the still radius.
  PipelineOptions kiosk = options;
  kiosk.two_sided_still_evidence_exponent = 0.01;
  const Fix two_still = StillFix(site, kiosk, RangingMode::kTwoSided, 1.07, 0, 40);
  const Fix two_walk = StillFix(site, options, RangingMode::kTwoSided, 1.07, 0, 40);
  EXPECT_GT(two_still.accuracy_m, 1.3 * two_walk.accuracy_m);
  EXPECT_EQ(two_still.position_m, two_walk.position_m);
  options.motion.adaptive_speed = same.motion.adaptive_speed = false;
  EXPECT_DOUBLE_EQ(StillFix(site, options, RangingMode::kOneSided, 0.0, 2600, 40).accuracy_m,
                   StillFix(site, same, RangingMode::kOneSided, 0.0, 2600, 40).accuracy_m);
}

// Standing still at a site without offsets, the offsets are learned from fixes at one place,
// whose error they take in whole: the radius is then no smaller than a fix good enough to learn
// from may be off (8 m), though the filter's own is smaller, and learning goes on.
TEST(PipelineTest, OffsetsLearnedStandingStillBoundTheRadius) {
  Site site = SquareSite();
  const PipelineOptions options;
  auto pipeline = Pipeline::Create(site, options);
  ASSERT_TRUE(pipeline.has_value()) << pipeline.error().ToString();
  std::optional<Fix> fix;
  for (int k = 0; k < 600; ++k) {
    fix = (*pipeline)->OnRange(
        RangesFrom(site, {7.0, 12.0, 1.2}, 0.25 * k, RangingMode::kOneSided, 0.0, 2600));
  }
  ASSERT_TRUE(fix.has_value());
  const Fix& learned = *fix;
  const std::vector<LearnedOffset> offsets = (*pipeline)->Offsets();
  ASSERT_EQ(offsets.size(), 1u);
  EXPECT_EQ(offsets[0].source, OffsetSource::kLearned);
  EXPECT_EQ(offsets[0].places, 1u);
  EXPECT_GE(learned.accuracy_m, options.self_calibration.max_fix_accuracy_m);
  EXPECT_LT(learned.estimate.accuracy_m, options.self_calibration.max_fix_accuracy_m);

  // The site's offset: the still model's radius alone.
  site.offsets.push_back(
      {{*ParseOui("aa:00:00"), SubBand::k5gLow, RangingMode::kOneSided}, 2600.0});
  const Fix known = StillFix(site, options, RangingMode::kOneSided, 0.0, 2600, 600);
  EXPECT_LT(known.accuracy_m, options.self_calibration.max_fix_accuracy_m);
  EXPECT_DOUBLE_EQ(known.accuracy_m, known.estimate.accuracy_m);
}

TEST(PipelineTest, RejectsBadOptions) {
  PipelineOptions options;
  options.burst_size = 0;
  EXPECT_FALSE(Pipeline::Create(SquareSite(), options).has_value());
  options = PipelineOptions{};
  options.motion.speed_mps = -1;
  EXPECT_FALSE(Pipeline::Create(SquareSite(), options).has_value());
  for (const double exponent : {0.0, -0.5, 1.5}) {
    options = PipelineOptions{};
    options.evidence_exponent = exponent;
    EXPECT_FALSE(Pipeline::Create(SquareSite(), options).has_value()) << exponent;
    options = PipelineOptions{};
    options.two_sided_evidence_exponent = exponent;
    EXPECT_FALSE(Pipeline::Create(SquareSite(), options).has_value()) << exponent;
    options = PipelineOptions{};
    options.still_evidence_exponent = exponent;
    EXPECT_FALSE(Pipeline::Create(SquareSite(), options).has_value()) << exponent;
    options = PipelineOptions{};
    options.two_sided_still_evidence_exponent = exponent;
    EXPECT_FALSE(Pipeline::Create(SquareSite(), options).has_value()) << exponent;
  }
}

}  // namespace
}  // namespace rttloc::core
