#include "core/calibration.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

const OffsetKey kOneSided{*ParseOui("a0:b1:c2"), SubBand::k5gLow, RangingMode::kOneSided};
const OffsetKey kTwoSided{*ParseOui("a0:b1:c2"), SubBand::k5gLow, RangingMode::kTwoSided};

// Draws ranges from a model by inverting its CDF on a fine grid of y, at distances 2, 2.5, .. 60 m.
std::vector<CalibrationSample> Draw(const ObservationModel& model, const OffsetKey& key,
                                    double offset_m, int count, unsigned seed, int group = 0) {
  std::mt19937 random(seed);
  const double step = 0.01;
  std::vector<std::vector<double>> cdfs;
  for (double x = 2.0; x <= 60.0; x += 0.5) {
    std::vector<double> cdf;
    double total = 0.0;
    for (double y = -30.0; y < 250.0; y += step) cdf.push_back(total += model.Density(y, x) * step);
    for (double& value : cdf) value /= total;
    cdfs.push_back(std::move(cdf));
  }
  std::vector<CalibrationSample> samples;
  for (int i = 0; i < count; ++i) {
    const size_t which = random() % cdfs.size();
    const double u = std::uniform_real_distribution<double>(0.0, 1.0)(random);
    const auto& cdf = cdfs[which];
    const double y = -30.0 + step * static_cast<double>(
                                        std::lower_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
    samples.push_back({key, offset_m + y, 2.0 + 0.5 * static_cast<double>(which), group});
  }
  return samples;
}

// The q-quantile of the reported range at distance x under `model` shifted by `offset_m`.
double Quantile(const ObservationModel& model, double offset_m, double x_m, double q) {
  const double step = 0.005;
  double total = 0.0;
  for (double y = -30.0; y < 250.0; y += step) total += model.Density(y, x_m) * step;
  double cumulative = 0.0;
  for (double y = -30.0; y < 250.0; y += step) {
    cumulative += model.Density(y, x_m) * step;
    if (cumulative >= q * total) return y + offset_m;
  }
  return 250.0 + offset_m;
}

double MeanLogLikelihood(const std::vector<CalibrationSample>& samples,
                         const ObservationModel& model, double offset_m) {
  double total = 0.0;
  for (const auto& s : samples)
    total += std::log(model.Density(s.measured_m - offset_m, s.distance_m));
  return total / static_cast<double>(samples.size());
}

TEST(CalibrationTest, MaximumLikelihoodRecoversAOneSidedOffsetDespiteTheTail) {
  const OneSidedModel model{OneSidedModelParams{}};
  std::vector<CalibrationSample> samples = Draw(model, kOneSided, 2612.0, 3000, 1);
  // Add 5% gross outliers 100-300 m long: they drag a mean, not the likelihood fit.
  std::mt19937 random(2);
  for (int i = 0; i < 150; ++i) {
    const double x = 10.0 + i % 40;
    samples.push_back(
        {kOneSided, 2612.0 + x + std::uniform_real_distribution<>(100, 300)(random), x});
  }
  const auto fits = FitOffsets(samples, model, TwoSidedRatioModel{TwoSidedModelParams{}});
  ASSERT_EQ(fits.size(), 1u);
  EXPECT_EQ(fits[0].key, kOneSided);
  EXPECT_EQ(fits[0].n, 3150u);
  EXPECT_NEAR(fits[0].offset_m, 2612.0, 0.6);
  EXPECT_LT(fits[0].ci95_low_m, fits[0].offset_m);
  EXPECT_GT(fits[0].ci95_high_m, fits[0].offset_m);
  EXPECT_LT(fits[0].ci95_high_m - fits[0].ci95_low_m, 2.0);
  double mean_excess = 0.0;
  for (const auto& s : samples)
    mean_excess += s.measured_m - OneSidedMean(model.params(), s.distance_m);
  EXPECT_GT(mean_excess / samples.size() - 2612.0, 5.0);  // what a mean would have said
}

TEST(CalibrationTest, OffsetsAreFittedPerGroupAndKey) {
  const TwoSidedRatioModel two{TwoSidedModelParams{}};
  const OneSidedModel one{OneSidedModelParams{}};
  std::vector<CalibrationSample> samples = Draw(two, kTwoSided, 1.2, 1500, 3, 0);
  auto more = Draw(two, kTwoSided, -0.8, 1500, 4, 1);
  samples.insert(samples.end(), more.begin(), more.end());
  const auto fits = FitOffsets(samples, one, two);
  ASSERT_EQ(fits.size(), 2u);
  EXPECT_EQ(fits[0].group, 0);
  EXPECT_NEAR(fits[0].offset_m, 1.2, 0.1);
  EXPECT_EQ(fits[1].group, 1);
  EXPECT_NEAR(fits[1].offset_m, -0.8, 0.1);
}

// Ranges whose error is shared within each of `clusters` places (a bias of sd 1 m per place), as
// position-dependent errors are: the profile interval thinks it has thousands of independent
// ranges, the cluster bootstrap knows it has `clusters` places.
TEST(CalibrationTest, IntervalsWidenWhenRangesShareTheirErrorByPlace) {
  const TwoSidedRatioModel two{TwoSidedModelParams{}};
  const OneSidedModel one{OneSidedModelParams{}};
  std::mt19937 random(11);
  std::normal_distribution<double> bias_m(0.0, 1.0);
  std::vector<CalibrationSample> samples;
  for (int place = 0; place < 20; ++place) {
    auto more = Draw(two, kTwoSided, 1.0 + bias_m(random), 200, 100 + place);
    for (CalibrationSample& sample : more) sample.cluster = place;
    samples.insert(samples.end(), more.begin(), more.end());
  }
  const auto profile = FitOffsets(samples, one, two, /*bootstrap_draws=*/0);
  const auto bootstrap = FitOffsets(samples, one, two);
  ASSERT_EQ(profile.size(), 1u);
  ASSERT_EQ(bootstrap.size(), 1u);
  EXPECT_EQ(bootstrap[0].clusters, 20u);
  EXPECT_DOUBLE_EQ(bootstrap[0].offset_m, profile[0].offset_m);
  const double profile_half_m = 0.5 * (profile[0].ci95_high_m - profile[0].ci95_low_m);
  const double bootstrap_half_m = 0.5 * (bootstrap[0].ci95_high_m - bootstrap[0].ci95_low_m);
  EXPECT_LT(profile_half_m, 0.15);
  // The mean of 20 biases of sd 1 m has an sd of 0.22 m: a 95% interval of about +-0.45 m.
  EXPECT_GT(bootstrap_half_m, 0.25);
  EXPECT_LT(bootstrap_half_m, 1.0);
  EXPECT_LE(bootstrap[0].ci95_low_m, profile[0].ci95_low_m);
  EXPECT_GE(bootstrap[0].ci95_high_m, profile[0].ci95_high_m);
  EXPECT_LT(bootstrap[0].ci95_low_m, 1.0);
  EXPECT_GT(bootstrap[0].ci95_high_m, 1.0);

  // Too few places to resample: the profile interval alone.
  for (CalibrationSample& sample : samples) sample.cluster %= 4;
  const auto few = FitOffsets(samples, one, two);
  EXPECT_EQ(few[0].clusters, 4u);
  EXPECT_DOUBLE_EQ(few[0].ci95_low_m, profile[0].ci95_low_m);
  EXPECT_DOUBLE_EQ(few[0].ci95_high_m, profile[0].ci95_high_m);
}

TEST(CalibrationTest, MedianOffsetsAreTheMedianExcess) {
  std::vector<CalibrationSample> samples;
  for (double excess : {0.5, 2.0, 1.0, 9.0, 1.5})
    samples.push_back({kTwoSided, 10.0 + excess, 10.0});
  const auto fits = MedianOffsets(samples);
  ASSERT_EQ(fits.size(), 1u);
  EXPECT_DOUBLE_EQ(fits[0].offset_m, 1.5);
  EXPECT_LE(fits[0].ci95_low_m, 1.5);
  EXPECT_GE(fits[0].ci95_high_m, 1.5);
}

TEST(CalibrationTest, TwoSidedModelFitDescribesTheRangesOfItsTruth) {
  TwoSidedModelParams truth;
  truth.ratio_left = 1.0;
  truth.width_left = 0.015;
  truth.ratio_right = 1.12;
  truth.width_right = 0.06;
  truth.soft_m = 0.5;
  truth.outliers.weight = 0.03;
  const TwoSidedRatioModel model(truth);
  const auto samples = Draw(model, kTwoSided, 0.7, 4000, 5);
  auto fit = FitTwoSidedModel(samples, TwoSidedModelParams{});
  ASSERT_TRUE(fit.has_value()) << fit.error().ToString();
  EXPECT_EQ(fit->samples, 4000u);
  // The fit is at least as likely as the truth (the optimiser works) and describes the same ranges:
  // its quantiles of the reported range match the truth's at short, middle and long distances.
  // (Single parameters are not: a collapsed flat top with soft shoulders fits about as well.)
  EXPECT_GE(fit->mean_log_likelihood + 1e-6, MeanLogLikelihood(samples, model, 0.7));
  const TwoSidedRatioModel fitted(fit->params);
  for (double x : {4.0, 15.0, 40.0}) {
    for (double q : {0.1, 0.5, 0.9}) {
      const double want = Quantile(model, 0.7, x, q);
      EXPECT_NEAR(Quantile(fitted, fit->offsets[0].offset_m, x, q), want, 0.02 * want + 0.1)
          << "x=" << x << " q=" << q;
    }
  }
  ASSERT_EQ(fit->offsets.size(), 1u);
  EXPECT_NEAR(fit->offsets[0].offset_m, 0.7, 0.15);
}

TEST(CalibrationTest, TwoSidedModelFitNeedsEnoughRanges) {
  const auto samples = Draw(TwoSidedRatioModel{TwoSidedModelParams{}}, kTwoSided, 0.0, 50, 6);
  auto fit = FitTwoSidedModel(samples, TwoSidedModelParams{});
  ASSERT_FALSE(fit.has_value());
  EXPECT_NE(fit.error().message.find("200"), std::string::npos);
}

// A successful range on 5200 MHz.
RangeResult Success(const MacAddress& bssid, RangingMode mode, double dist_m) {
  RangeResult result;
  result.bssid = bssid;
  result.status = RangeStatus::kSuccess;
  result.mode = mode;
  result.freq_mhz = 5200;
  result.dist_m = dist_m;
  return result;
}

TEST(CalibrationTest, SamplesUseTruthAndThe3dDistance) {
  Site site = testing::OpenSite(20, 20);
  site.floors[0].z_m = 2.0;
  site.aps = {testing::MakeAp("a", 3, 4, 6.5, {"a0:b1:c2:00:00:01"})};
  Replay replay;
  replay.truth = {{0.0, {0, 0, 1.2}, 0}, {2.0, {2, 0, 1.2}, 0}};
  const RangeResult result = Success(site.aps[0].bssids[0], RangingMode::kOneSided, 2620.0);
  RangeResult silent = result;
  silent.status = RangeStatus::kNoResponse;
  replay.ranges = {{1.0, {result, silent}}, {9.0, {result}}};  // t = 9 has no truth
  const auto samples = CollectCalibrationSamples(site, replay, 1.0);
  ASSERT_EQ(samples.size(), 1u);
  EXPECT_EQ(samples[0].key, kOneSided);
  EXPECT_DOUBLE_EQ(samples[0].measured_m, 2620.0);
  // Device at (1, 0) interpolated, z = 2 + 1; AP at z = 2 + 6.5.
  EXPECT_NEAR(samples[0].distance_m, std::sqrt(4.0 + 16.0 + 5.5 * 5.5), 1e-9);
}

TEST(CalibrationTest, ATruthHeightIsUsedAndSamplesAtOnePositionShareAPoint) {
  Site site = testing::OpenSite(20, 20);
  site.aps = {testing::MakeAp("a", 3, 4, 6.5, {"a0:b1:c2:00:00:01"})};
  Replay replay;
  TruthEvent at_ap_height{0.0, {0, 0, 6.5}, 0, true};
  TruthEvent later = at_ap_height;
  later.t_s = 1.0;
  TruthEvent elsewhere{2.0, {5, 4, 0}, 0, false};  // no z: the device height
  replay.truth = {at_ap_height, later, elsewhere};
  const RangeResult result = Success(site.aps[0].bssids[0], RangingMode::kOneSided, 2620.0);
  replay.ranges = {{0.0, {result}}, {1.0, {result}}, {2.0, {result}}};
  const auto samples = CollectCalibrationSamples(site, replay, 1.5);
  ASSERT_EQ(samples.size(), 3u);
  EXPECT_NEAR(samples[0].distance_m, 5.0, 1e-9);
  EXPECT_NEAR(samples[2].distance_m, std::sqrt(4.0 + 25.0), 1e-9);
  EXPECT_EQ(samples[0].point, samples[1].point);
  EXPECT_NE(samples[0].point, samples[2].point);
  // (0, 0) and (5, 4) lie in one cluster cell of the AP.
  EXPECT_EQ(samples[0].cluster, samples[2].cluster);
}

TEST(CalibrationTest, ClustersAreOneApNearOnePlace) {
  Site site = testing::OpenSite(40, 20);
  site.aps = {testing::MakeAp("a", 3, 4, 6.5, {"a0:b1:c2:00:00:01"}),
              testing::MakeAp("b", 30, 4, 6.5, {"a0:b1:c2:00:00:02"})};
  Replay replay;
  replay.truth = {
      {0.0, {1, 1, 1.2}, 0}, {1.0, {2, 2, 1.2}, 0}, {2.0, {1 + kClusterCellM, 1, 1.2}, 0}};
  const RangeResult a = Success(site.aps[0].bssids[0], RangingMode::kTwoSided, 5.0);
  const RangeResult b = Success(site.aps[1].bssids[0], RangingMode::kTwoSided, 5.0);
  replay.ranges = {{0.0, {a, b}}, {1.0, {a}}, {2.0, {a}}};
  const auto samples = CollectCalibrationSamples(site, replay, 1.2);
  ASSERT_EQ(samples.size(), 4u);
  EXPECT_NE(samples[0].cluster, samples[1].cluster);  // another AP at the same place
  EXPECT_EQ(samples[0].cluster, samples[2].cluster);  // the same AP a metre away
  EXPECT_NE(samples[0].cluster, samples[3].cluster);  // the same AP a cell away
  // The same place in another replay is the same cluster; in another group it is not.
  const auto again = CollectCalibrationSamples(site, replay, 1.2);
  EXPECT_EQ(again[0].cluster, samples[0].cluster);
  EXPECT_NE(CollectCalibrationSamples(site, replay, 1.2, 1)[0].cluster, samples[0].cluster);
}

TEST(CalibrationTest, OnePlaceIsOneKnownPointInEveryReplayThatGoesThere) {
  Site site = testing::OpenSite(40, 20);
  site.aps = {testing::MakeAp("a", 3, 4, 6.5, {"a0:b1:c2:00:00:01"})};
  const RangeResult a = Success(site.aps[0].bssids[0], RangingMode::kTwoSided, 5.0);
  Replay first, second;
  first.truth = {{0.0, {1, 1, 1.2}, 0}, {1.0, {5, 1, 1.2}, 0}};
  first.ranges = {{0.0, {a}}, {1.0, {a}}};
  second.truth = {{0.0, {9, 1, 1.2}, 0}, {1.0, {1, 1, 1.2}, 0}};
  second.ranges = {{0.0, {a}}, {1.0, {a}}};
  // Alone, each replay numbers its own points from 0.
  EXPECT_EQ(CollectCalibrationSamples(site, second, 1.2)[0].point, 0);
  KnownPointIndex points;
  const auto from_first = CollectCalibrationSamples(site, first, 1.2, 0, &points);
  const auto from_second = CollectCalibrationSamples(site, second, 1.2, 0, &points);
  ASSERT_EQ(from_first.size(), 2u);
  ASSERT_EQ(from_second.size(), 2u);
  EXPECT_NE(from_first[0].point, from_first[1].point);
  EXPECT_NE(from_second[0].point, from_first[0].point);  // (9, 1): a third place
  EXPECT_NE(from_second[0].point, from_first[1].point);
  EXPECT_EQ(from_second[1].point, from_first[0].point);  // (1, 1) again
}

TEST(CalibrationTest, PointsNeededGrowWithTheToleranceTightening) {
  const OneSidedModel one_sided{OneSidedModelParams{}};
  const TwoSidedRatioModel two_sided{TwoSidedModelParams{}};
  auto samples = Draw(one_sided, kOneSided, 2600.0, 1600, 9);
  for (size_t i = 0; i < samples.size(); ++i) samples[i].point = static_cast<int>(i % 40);
  auto needed = [&](double tolerance_m) {
    const auto report = PointsToTolerance(samples, one_sided, two_sided, tolerance_m, 10, 3);
    EXPECT_EQ(report.size(), 1u);
    EXPECT_EQ(report[0].points, 40u);
    return report[0];
  };
  const PointsNeeded loose = needed(1000.0), medium = needed(1.0), exact = needed(1e-9);
  EXPECT_EQ(loose.median_needed, 1u);
  EXPECT_EQ(loose.worst_needed, 1u);
  EXPECT_GT(medium.median_needed, 1u);
  EXPECT_LT(medium.median_needed, 40u);
  EXPECT_GE(medium.worst_needed, medium.median_needed);
  EXPECT_EQ(exact.median_needed, 40u);  // only all of them give the all-points fit
}

}  // namespace
}  // namespace rttloc::core
