#include "core/evaluation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace rttloc::core {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

TEST(PercentileTest, InterpolatesLinearlyBetweenOrderStatistics) {
  const std::vector<double> sorted = {1.0, 2.0, 4.0, 8.0, 16.0};
  EXPECT_DOUBLE_EQ(PercentileOfSorted(sorted, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(PercentileOfSorted(sorted, 0.5), 4.0);
  EXPECT_DOUBLE_EQ(PercentileOfSorted(sorted, 1.0), 16.0);
  // h = 4 * 0.9 = 3.6: 8 + 0.6 * (16 - 8).
  EXPECT_DOUBLE_EQ(PercentileOfSorted(sorted, 0.9), 12.8);
  // h = 4 * 0.3 = 1.2: 2 + 0.2 * (4 - 2).
  EXPECT_DOUBLE_EQ(PercentileOfSorted(sorted, 0.3), 2.4);
  EXPECT_DOUBLE_EQ(PercentileOfSorted(sorted, 1.5), 16.0);  // clamped
  EXPECT_TRUE(std::isnan(PercentileOfSorted({}, 0.5)));
  EXPECT_TRUE(std::isnan(PercentileOfSorted(sorted, kNan)));
}

TEST(PercentileTest, TheMedianOfAnyOrderIsTheMiddlePercentile) {
  EXPECT_DOUBLE_EQ(Median({16.0, 1.0, 8.0, 2.0, 4.0}), 4.0);
  EXPECT_DOUBLE_EQ(Median({8.0, 1.0, 4.0, 2.0}), 3.0);  // the two middle values' mean
  EXPECT_DOUBLE_EQ(Median({8.0, 1.0, 4.0, 2.0}), PercentileOfSorted({1.0, 2.0, 4.0, 8.0}, 0.5));
  EXPECT_DOUBLE_EQ(Median({-2.5}), -2.5);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(ErrorStatsTest, HandComputedFiveElements) {
  const ErrorStats stats = ComputeErrorStats({3.0, 1.0, 4.0, 1.0, 5.0});  // sorted 1 1 3 4 5
  EXPECT_EQ(stats.count, 5u);
  EXPECT_DOUBLE_EQ(stats.median, 3.0);
  EXPECT_DOUBLE_EQ(stats.p90, 4.6);  // h = 3.6: 4 + 0.6
  EXPECT_DOUBLE_EQ(stats.p95, 4.8);  // h = 3.8: 4 + 0.8
  EXPECT_DOUBLE_EQ(stats.rms, std::sqrt((9.0 + 1.0 + 16.0 + 1.0 + 25.0) / 5.0));
  EXPECT_DOUBLE_EQ(stats.max, 5.0);
  EXPECT_DOUBLE_EQ(stats.mean, 14.0 / 5.0);
}

TEST(ErrorStatsTest, EvenCountMedianIsTheMidpoint) {
  const ErrorStats stats = ComputeErrorStats({10.0, 2.0, 6.0, 4.0});  // 2 4 6 10
  EXPECT_DOUBLE_EQ(stats.median, 5.0);
  EXPECT_DOUBLE_EQ(stats.p90, 8.8);  // h = 2.7: 6 + 0.7 * 4
}

TEST(ErrorStatsTest, OneAndTwoElements) {
  const ErrorStats one = ComputeErrorStats({2.5});
  EXPECT_EQ(one.count, 1u);
  EXPECT_DOUBLE_EQ(one.median, 2.5);
  EXPECT_DOUBLE_EQ(one.p90, 2.5);
  EXPECT_DOUBLE_EQ(one.p95, 2.5);
  EXPECT_DOUBLE_EQ(one.rms, 2.5);
  EXPECT_DOUBLE_EQ(one.max, 2.5);

  const ErrorStats two = ComputeErrorStats({3.0, 1.0});
  EXPECT_EQ(two.count, 2u);
  EXPECT_DOUBLE_EQ(two.median, 2.0);
  EXPECT_DOUBLE_EQ(two.p90, 2.8);
  EXPECT_DOUBLE_EQ(two.p95, 2.9);
  EXPECT_DOUBLE_EQ(two.rms, std::sqrt(5.0));
  EXPECT_DOUBLE_EQ(two.mean, 2.0);
}

TEST(ErrorStatsTest, EmptyGivesCountZeroAndNaN) {
  const ErrorStats stats = ComputeErrorStats({});
  EXPECT_EQ(stats.count, 0u);
  for (double v : {stats.median, stats.p90, stats.p95, stats.rms, stats.max, stats.mean}) {
    EXPECT_TRUE(std::isnan(v));
  }
}

TEST(ErrorStatsTest, NonFiniteValuesAreLeftOut) {
  const ErrorStats stats =
      ComputeErrorStats({1.0, kNan, 3.0, std::numeric_limits<double>::infinity()});
  EXPECT_EQ(stats.count, 2u);
  EXPECT_DOUBLE_EQ(stats.median, 2.0);
  EXPECT_DOUBLE_EQ(stats.max, 3.0);
  EXPECT_EQ(ComputeErrorStats({kNan}).count, 0u);
}

TEST(LatencyStatsTest, MedianP99AndMax) {
  std::vector<double> values;
  for (int i = 100; i >= 0; --i) values.push_back(static_cast<double>(i));  // 0..100
  const LatencyStats stats = ComputeLatencyStats(values);
  EXPECT_EQ(stats.count, 101u);
  EXPECT_DOUBLE_EQ(stats.median, 50.0);
  EXPECT_DOUBLE_EQ(stats.p99, 99.0);
  EXPECT_DOUBLE_EQ(stats.max, 100.0);

  const LatencyStats small = ComputeLatencyStats({0.5, 1.5, 0.25});  // 0.25 0.5 1.5
  EXPECT_DOUBLE_EQ(small.median, 0.5);
  EXPECT_DOUBLE_EQ(small.p99, 0.5 + 0.98 * 1.0);  // h = 1.98
  const LatencyStats empty = ComputeLatencyStats({});
  EXPECT_EQ(empty.count, 0u);
  EXPECT_TRUE(std::isnan(empty.median));
  EXPECT_TRUE(std::isnan(empty.p99));
}

TEST(HorizontalErrorTest, IgnoresHeight) {
  TruthEvent truth;
  truth.position = Eigen::Vector3d(3.0, 4.0, 1.2);
  EXPECT_DOUBLE_EQ(HorizontalErrorM(Eigen::Vector2d(0.0, 0.0), truth), 5.0);
}

TruthEvent Sample(double t_s, double x, double y, int level = 0, double z = 1.2) {
  TruthEvent e;
  e.t_s = t_s;
  e.position = Eigen::Vector3d(x, y, z);
  e.level = level;
  return e;
}

TEST(TruthTrackTest, InterpolatesLinearlyBetweenCloseSamples) {
  const TruthTrack track({Sample(1.0, 0.0, 0.0), Sample(2.0, 10.0, -4.0, 0, 1.0)}, 2.0);
  auto truth = track.TruthAt(1.25);
  ASSERT_TRUE(truth.has_value());
  EXPECT_DOUBLE_EQ(truth->t_s, 1.25);
  EXPECT_DOUBLE_EQ(truth->position.x(), 2.5);
  EXPECT_DOUBLE_EQ(truth->position.y(), -1.0);
  EXPECT_DOUBLE_EQ(truth->position.z(), 1.15);
  EXPECT_EQ(truth->level, 0);
  // Exact sample times give the samples.
  EXPECT_DOUBLE_EQ(track.TruthAt(2.0)->position.x(), 10.0);
  EXPECT_DOUBLE_EQ(track.TruthAt(1.0)->position.x(), 0.0);
}

TEST(TruthTrackTest, SortsItsSamples) {
  const TruthTrack track({Sample(2.0, 10.0, 0.0), Sample(1.0, 0.0, 0.0)});
  EXPECT_DOUBLE_EQ(track.TruthAt(1.5)->position.x(), 5.0);
}

TEST(TruthTrackTest, AcrossAGapOnlyTheNearestSampleWithinHalfTheGapAnswers) {
  const TruthTrack track({Sample(0.0, 0.0, 0.0), Sample(10.0, 50.0, 0.0)}, 2.0);
  auto near_first = track.TruthAt(0.8);
  ASSERT_TRUE(near_first.has_value());
  EXPECT_DOUBLE_EQ(near_first->position.x(), 0.0);  // not interpolated across the gap
  EXPECT_DOUBLE_EQ(near_first->t_s, 0.0);           // the sample as recorded
  auto near_second = track.TruthAt(9.0);
  ASSERT_TRUE(near_second.has_value());
  EXPECT_DOUBLE_EQ(near_second->position.x(), 50.0);
  EXPECT_FALSE(track.TruthAt(1.01).has_value());
  EXPECT_FALSE(track.TruthAt(5.0).has_value());
}

TEST(TruthTrackTest, DoesNotInterpolateBetweenLevels) {
  const TruthTrack track({Sample(0.0, 0.0, 0.0, 0), Sample(1.0, 4.0, 0.0, 1)}, 2.0);
  auto early = track.TruthAt(0.3);
  ASSERT_TRUE(early.has_value());
  EXPECT_EQ(early->level, 0);
  EXPECT_DOUBLE_EQ(early->position.x(), 0.0);
  auto late = track.TruthAt(0.7);
  ASSERT_TRUE(late.has_value());
  EXPECT_EQ(late->level, 1);
  EXPECT_DOUBLE_EQ(late->position.x(), 4.0);
}

TEST(TruthTrackTest, BeforeTheFirstAndAfterTheLastSample) {
  const TruthTrack track({Sample(5.0, 1.0, 1.0), Sample(6.0, 2.0, 2.0)}, 2.0);
  EXPECT_DOUBLE_EQ(track.TruthAt(4.0)->position.x(), 1.0);  // within max_gap / 2
  EXPECT_FALSE(track.TruthAt(3.9).has_value());
  EXPECT_DOUBLE_EQ(track.TruthAt(7.0)->position.x(), 2.0);
  EXPECT_FALSE(track.TruthAt(7.1).has_value());
}

TEST(TruthTrackTest, EmptyBadAndZeroGapTracks) {
  EXPECT_FALSE(TruthTrack({}).TruthAt(0.0).has_value());
  const TruthTrack track({Sample(0.0, 0.0, 0.0), Sample(kNan, 9.0, 9.0), Sample(1.0, 2.0, 0.0)});
  EXPECT_EQ(track.size(), 2u);
  EXPECT_FALSE(track.TruthAt(kNan).has_value());
  const TruthTrack exact({Sample(0.0, 0.0, 0.0), Sample(1.0, 2.0, 0.0)}, -1.0);
  EXPECT_EQ(exact.max_gap_s(), 0.0);
  EXPECT_TRUE(exact.TruthAt(1.0).has_value());
  EXPECT_FALSE(exact.TruthAt(0.5).has_value());
}

TEST(TruthTrackTest, IsATruthSource) {
  const TruthTrack track({Sample(0.0, 0.0, 0.0), Sample(1.0, 2.0, 0.0)});
  const TruthSource& source = track;
  EXPECT_DOUBLE_EQ(source.TruthAt(0.5)->position.x(), 1.0);
}

TEST(EvaluationJsonTest, HasTheDesignShape) {
  const nlohmann::json j =
      EvaluationJson(ComputeErrorStats({1.0, 2.0, 3.0}), ComputeLatencyStats({0.5, 1.5}));
  EXPECT_EQ(j.at("fixes").get<int>(), 3);
  ASSERT_TRUE(j.at("error_m").is_object());
  for (const char* key : {"median", "p90", "p95", "rms", "max"}) {
    ASSERT_TRUE(j.at("error_m").contains(key)) << key;
    EXPECT_TRUE(j.at("error_m").at(key).is_number()) << key;
  }
  EXPECT_EQ(j.at("error_m").size(), 5u);
  EXPECT_DOUBLE_EQ(j.at("error_m").at("median").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j.at("error_m").at("max").get<double>(), 3.0);
  ASSERT_TRUE(j.at("update_ms").is_object());
  EXPECT_EQ(j.at("update_ms").size(), 3u);
  EXPECT_DOUBLE_EQ(j.at("update_ms").at("median").get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j.at("update_ms").at("p99").get<double>(), 1.49);
  EXPECT_DOUBLE_EQ(j.at("update_ms").at("max").get<double>(), 1.5);
  EXPECT_EQ(j.size(), 3u);
}

TEST(EvaluationJsonTest, NaNIsWrittenAsNull) {
  const nlohmann::json j = EvaluationJson(ComputeErrorStats({}), ComputeLatencyStats({}));
  EXPECT_EQ(j.at("fixes").get<int>(), 0);
  for (const char* key : {"median", "p90", "p95", "rms", "max"}) {
    EXPECT_TRUE(j.at("error_m").at(key).is_null()) << key;
  }
  EXPECT_TRUE(j.at("update_ms").at("median").is_null());
  EXPECT_TRUE(j.at("update_ms").at("p99").is_null());
  EXPECT_TRUE(j.at("update_ms").at("max").is_null());
  EXPECT_EQ(j.dump().find("NaN"), std::string::npos);
  EXPECT_NE(j.dump().find("\"median\":null"), std::string::npos);
}

}  // namespace
}  // namespace rttloc::core
