#include "core/sim/sim_world.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/band.h"
#include "core/offsets.h"
#include "core/sim/range_stats.h"
#include "core/sim/scenario.h"

namespace rttloc::core {
namespace {

// Horn 2022 eq. 2-3 with the paper's fitted values, spelled out so that the test does not share
// the simulator's defaults.
OneSidedRangeParams PaperParams() {
  OneSidedRangeParams params;
  params.paper.x0_m = 5.5;
  params.paper.alpha_per_m = 0.043;
  params.paper.amplitude = 2.23;
  params.paper.sigma0_m = 4.0;
  params.paper.sigma_slope = 0.55;
  params.paper.beta_per_m = 0.015;
  return params;
}
const OneSidedRangeParams kPaper = PaperParams();

struct Attempt {
  double distance_m;
  int obstacle_edges;
  bool answered;
  double range_m;  // offset-free, when answered
};

// One-sided bursts from every 2 m grid point of the box store's free floor to every radio of the
// 20 interior APs, in four independently seeded worlds: about 200,000 answered bursts.
class BoxStoreRanges : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    attempts_ = new std::vector<Attempt>();
    for (uint64_t seed = 1; seed <= 4; ++seed) {
      const SimWorld world(MakeBoxStore(), seed);
      Rng rng(MixSeed(seed, 99));
      for (double y = 1.0; y < 107.0; y += 2.0) {
        for (double x = 1.0; x < 82.0; x += 2.0) {
          const Eigen::Vector2d p(x, y);
          if (world.obstacles().InsideObstacle(p)) continue;
          for (size_t ap = 0; ap < world.scenario().aps.size(); ++ap) {
            if (!world.scenario().aps[ap].interior) continue;
            for (int radio = 0; radio < 2; ++radio) {
              const LinkState link = world.Link(static_cast<int>(ap), radio, p);
              const BurstOutcome burst = world.Burst(link, RangingMode::kOneSided, 20, 2, rng);
              attempts_->push_back(
                  {link.distance_m, link.obstacle_edges, burst.successes > 0, burst.range_m});
            }
          }
        }
      }
    }
  }
  static void TearDownTestSuite() { delete attempts_; }

  static std::vector<RangeSample> Answered() {
    std::vector<RangeSample> samples;
    for (const Attempt& a : *attempts_) {
      if (a.answered) samples.push_back({a.distance_m, a.range_m});
    }
    return samples;
  }
  static double ResponseRate(double lo_m, double hi_m, int min_edges = 0, int max_edges = 1 << 20) {
    int tried = 0, answered = 0;
    for (const Attempt& a : *attempts_) {
      if (a.distance_m < lo_m || a.distance_m >= hi_m || a.obstacle_edges < min_edges ||
          a.obstacle_edges > max_edges) {
        continue;
      }
      ++tried;
      answered += a.answered;
    }
    return tried > 0 ? static_cast<double>(answered) / tried : NAN;
  }

  static std::vector<Attempt>* attempts_;
};
std::vector<Attempt>* BoxStoreRanges::attempts_ = nullptr;

TEST_F(BoxStoreRanges, OneSidedMeanFollowsEq2AndSdFollowsEq3ByDistance) {
  const auto bins =
      BinByDistance(Answered(), {8, 11, 15, 20, 25, 30, 40, 50, 60, 70, 80, 90, 100}, kPaper);
  ASSERT_EQ(bins.size(), 12u);
  for (const DistanceBin& bin : bins) {
    SCOPED_TRACE(testing::Message() << bin.lo_m << "-" << bin.hi_m << " m, n=" << bin.count);
    EXPECT_GT(bin.count, 4000);
    EXPECT_NEAR(bin.mean_ratio / bin.eq2_ratio, 1.0, 0.03);
    if (bin.lo_m >= 11) {
      EXPECT_NEAR(bin.sd_m / bin.eq3_sd_m, 1.0, bin.lo_m >= 90 ? 0.2 : 0.12);
    }
  }
  // Figure 3: the mean ratio rises to about 1.8 near 30 m and falls again.
  EXPECT_GT(bins[5].mean_ratio, 1.75);
  EXPECT_LT(bins[11].mean_ratio, 1.3);
}

TEST_F(BoxStoreRanges, CloseToTheApTheSdIsSmallerThanEq3AsDocumented) {
  const auto bins = BinByDistance(Answered(), {5, 8, 11}, kPaper);
  ASSERT_EQ(bins.size(), 2u);
  // Mean ratio about 1.1 (eq. 2: 1.0 to 1.2), sd about half of eq. 3's 4-5 m.
  EXPECT_NEAR(bins[0].mean_ratio, bins[0].eq2_ratio, 0.05);
  EXPECT_LT(bins[0].sd_m, 0.6 * bins[0].eq3_sd_m);
  EXPECT_GT(bins[0].sd_m, 1.4);
  EXPECT_LT(bins[1].sd_m, bins[1].eq3_sd_m);
}

TEST_F(BoxStoreRanges, RatioHistogramIsRightSkewedWithFewRatiosBelowOne) {
  std::vector<double> ratios;
  for (const RangeSample& s : Answered()) ratios.push_back(s.range_m / s.distance_m);
  std::sort(ratios.begin(), ratios.end());
  const double n = static_cast<double>(ratios.size());
  auto fraction = [&](double lo, double hi) {
    return (std::lower_bound(ratios.begin(), ratios.end(), hi) -
            std::lower_bound(ratios.begin(), ratios.end(), lo)) /
           n;
  };
  double mean = 0.0;
  for (double r : ratios) mean += r / n;
  double m2 = 0.0, m3 = 0.0;
  for (double r : ratios) {
    m2 += (r - mean) * (r - mean) / n;
    m3 += std::pow(r - mean, 3) / n;
  }
  // Figure 4: few below 1, most between 1.1 and 2.2, a long right tail.
  EXPECT_LT(fraction(0.0, 1.0), 0.03);
  EXPECT_GT(fraction(1.1, 2.2), 0.8);
  EXPECT_GT(fraction(2.2, 100.0), 0.03);
  EXPECT_GT(fraction(2.6, 100.0), 0.01);
  EXPECT_GT(m3 / std::pow(m2, 1.5), 1.0);
  EXPECT_GT(ratios[static_cast<size_t>(0.5 * n)] - ratios[static_cast<size_t>(0.05 * n)], 0.0);
  EXPECT_GT(ratios[static_cast<size_t>(0.95 * n)] - ratios[static_cast<size_t>(0.5 * n)],
            1.5 * (ratios[static_cast<size_t>(0.5 * n)] - ratios[static_cast<size_t>(0.05 * n)]));
}

TEST_F(BoxStoreRanges, ResponseRateFallsWithDistanceAndThroughClutter) {
  const double near = ResponseRate(10, 20);
  const double middle = ResponseRate(40, 60);
  const double far = ResponseRate(80, 110);
  EXPECT_GT(near, 0.97);
  EXPECT_LT(middle, near);
  EXPECT_LT(far, middle - 0.15);
  EXPECT_LT(far, 0.75);
  EXPECT_GT(far, 0.2);
  // At the same distance, paths through many shelf faces answer less often.
  EXPECT_LT(ResponseRate(50, 70, 24), ResponseRate(50, 70, 0, 12) - 0.05);
}

TEST(SimWorldTest, RangeErrorIsPositionDependentAndPersistsWhileStandingStill) {
  const SimWorld world(MakeBoxStore(), 1);
  Rng rng(5);
  // Standing at one point, bursts vary only by the burst noise (about 1.4 m at 20 MHz).
  const Eigen::Vector2d spot(9.7, 40.0);
  const LinkState link = world.Link(5, 1, spot);  // ap-06, 5 GHz, about 30 m
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int i = 0; i < 400; ++i) {
    const BurstOutcome burst = world.Burst(link, RangingMode::kOneSided, 20, 2, rng);
    if (burst.successes != 2) continue;
    sum += burst.range_m;
    sum2 += burst.range_m * burst.range_m;
    ++n;
  }
  ASSERT_GT(n, 100);
  const double sd_still = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  EXPECT_NEAR(sd_still, 2.0 / std::sqrt(2.0), 0.25);
  // The excess field is smooth: nearly equal 0.5 m apart, unrelated 15 m apart.
  double c_near = 0, c_far = 0, v = 0;
  int m = 0;
  for (double y = 15.0; y < 55.0; y += 0.5) {
    for (double x : {9.7, 21.7, 33.7, 45.7}) {
      const double z = world.Link(5, 1, {x, y}).excess_z;
      c_near += z * world.Link(5, 1, {x, y + 0.5}).excess_z;
      c_far += z * world.Link(5, 1, {x + 15.0, y}).excess_z;
      v += z * z;
      ++m;
    }
  }
  EXPECT_GT(c_near / v, 0.9);
  EXPECT_LT(std::fabs(c_far / v), 0.3);
}

TEST(SimWorldTest, BssidsOfOneRadioRangeWithinAFewCentimetresBandsDiffer) {
  const SimWorld world(MakeBoxStore(), 2);
  Rng rng(6);
  double worst_m = 0.0, band_gap_m = 0.0;
  int bursts = 0;
  for (double y = 15.0; y < 50.0; y += 1.0) {
    const Eigen::Vector2d p(13.7, y);
    double range_by_radio[2] = {NAN, NAN};
    for (int radio = 0; radio < 2; ++radio) {
      const BurstOutcome burst =
          world.Burst(world.Link(0, radio, p), RangingMode::kOneSided, 20, 2, rng);
      if (burst.successes == 0) continue;
      ++bursts;
      const ApRadio& ap_radio = world.scenario().aps[0].radios[radio];
      std::vector<double> ranges;
      for (size_t slot = 0; slot < ap_radio.bssids.size(); ++slot) {
        const RangeResult result = world.ResultFor({0, radio, static_cast<int>(slot)}, burst,
                                                   RangingMode::kOneSided, 20, rng);
        ASSERT_EQ(result.status, RangeStatus::kSuccess);
        ranges.push_back(result.dist_m - world.OffsetM(0, radio, RangingMode::kOneSided));
      }
      const auto [lo, hi] = std::minmax_element(ranges.begin(), ranges.end());
      worst_m = std::max(worst_m, *hi - *lo);
      range_by_radio[radio] = ranges[0];
    }
    if (!std::isnan(range_by_radio[0]) && !std::isnan(range_by_radio[1])) {
      band_gap_m += std::fabs(range_by_radio[0] - range_by_radio[1]);
    }
  }
  ASSERT_GT(bursts, 50);
  EXPECT_LT(worst_m, 0.15);
  EXPECT_GT(band_gap_m / 35.0, 1.0);  // 2.4 and 5 GHz range differently
}

TEST(SimWorldTest, ResultsCarryTheOffsetOfTheirOuiSubBandAndMode) {
  const SimWorld world(MakeBoxStore(), 3);
  const OffsetTable table(world.scenario().site.offsets);
  Rng rng(7);
  for (size_t ap = 0; ap < world.scenario().aps.size(); ++ap) {
    for (int radio = 0; radio < 2; ++radio) {
      const ApRadio& ap_radio = world.scenario().aps[ap].radios[radio];
      const SubBand band = *SubBandFromFrequency(ap_radio.freq_mhz);
      for (RangingMode mode : {RangingMode::kOneSided, RangingMode::kTwoSided}) {
        BurstOutcome burst;
        burst.attempts = 2;
        burst.successes = 2;
        burst.range_m = 30.0;
        const RangeResult result =
            world.ResultFor({static_cast<int>(ap), radio, 0}, burst, mode, 20, rng);
        const double offset = *table.Find({world.scenario().aps[ap].oui, band, mode});
        EXPECT_NEAR(result.dist_m - 30.0, offset, 0.1);
        EXPECT_EQ(result.freq_mhz, ap_radio.freq_mhz);
        EXPECT_EQ(result.mode, mode);
        EXPECT_EQ(result.attempts, 2);
        ASSERT_TRUE(result.rssi_dbm.has_value());
        ASSERT_TRUE(result.dist_sd_m.has_value());
      }
    }
  }
}

TEST(SimWorldTest, ScansHearNearApsMoreOftenThanFarOnesAndReportTheirRadios) {
  const SimWorld world(MakeBoxStore(), 4);
  Rng rng(8);
  const Eigen::Vector2d spot(9.7, 20.0);  // near ap-05 (17, 25), far from ap-19 (78, 84)
  int heard_near = 0, heard_far = 0;
  for (int i = 0; i < 60; ++i) {
    for (const ScanBss& bss : world.Scan(spot, false, rng)) {
      const auto ref = world.FindBssid(bss.bssid);
      ASSERT_TRUE(ref.has_value());
      const ApRadio& radio = world.RadioOf(*ref);
      EXPECT_EQ(bss.freq_mhz, radio.freq_mhz);
      EXPECT_EQ(bss.bw_mhz, radio.bw_mhz);
      EXPECT_FALSE(bss.ftm_responder);
      EXPECT_FALSE(bss.ssid.empty());
      heard_near += world.scenario().site.aps[ref->ap].id == "ap-05";
      heard_far += world.scenario().site.aps[ref->ap].id == "ap-19";
    }
  }
  EXPECT_GT(heard_near, 60 * 5 * 9 / 10);  // 5 BSSIDs, nearly every scan
  EXPECT_LT(heard_far, heard_near - 30);   // ap-19 is about 95 m away, through shelves and a wall
  EXPECT_GT(world.ScanDetectProbability(-70), world.ScanDetectProbability(-85));
  EXPECT_GT(world.ScanDetectProbability(-85), world.ScanDetectProbability(-95));
}

TEST(SimWorldTest, TwoSidedRatiosInTheOpenAreMostlyWithin1p07And1p17) {
  // An empty 100 x 100 m hall with one AP: line of sight everywhere.
  Scenario hall = MakeBoxStore();
  hall.site.obstacles.clear();
  hall.site.walls.clear();
  hall.site.bounds_max = {100, 100};
  const SimWorld world(std::move(hall), 5);
  Rng rng(9);
  int inside = 0, n = 0;
  for (double y = 1.0; y < 100.0; y += 2.0) {
    for (double x = 1.0; x < 100.0; x += 2.0) {
      const LinkState link = world.Link(0, 1, {x, y});
      if (link.distance_m < 20.0) continue;
      const BurstOutcome burst = world.Burst(link, RangingMode::kTwoSided, 80, 2, rng);
      if (burst.successes == 0) continue;
      const double ratio = burst.range_m / link.distance_m;
      inside += ratio >= 1.07 && ratio <= 1.17;
      ++n;
    }
  }
  ASSERT_GT(n, 1000);
  EXPECT_GT(static_cast<double>(inside) / n, 0.6);
}

TEST(SimWorldTest, HotelLinksAllCrossAWallAndCarryItsExcess) {
  const SimWorld world(MakeHotel(), 1);
  for (const LineSegment& edge : world.scenario().walk_graph.Edges()) {
    const Eigen::Vector2d p = 0.5 * (edge.from + edge.to);
    for (size_t ap = 0; ap < world.scenario().aps.size(); ++ap) {
      const LinkState link = world.Link(static_cast<int>(ap), 0, p);
      EXPECT_GE(link.obstacle_edges, 1);
      EXPECT_GE(link.one_sided_crossing_excess_m, 1.0);
    }
  }
}

TEST(SimWorldTest, SameSeedSameWorldOtherSeedOtherWorld) {
  const SimWorld a(MakeBoxStore(), 11), b(MakeBoxStore(), 11), c(MakeBoxStore(), 12);
  const Eigen::Vector2d p(21.7, 33.0);
  EXPECT_EQ(a.Link(3, 1, p).excess_z, b.Link(3, 1, p).excess_z);
  EXPECT_EQ(a.Link(3, 1, p).rssi_dbm, b.Link(3, 1, p).rssi_dbm);
  EXPECT_NE(a.Link(3, 1, p).excess_z, c.Link(3, 1, p).excess_z);
  EXPECT_EQ(a.Link(3, 1, p).distance_m, c.Link(3, 1, p).distance_m);
}

}  // namespace
}  // namespace rttloc::core
