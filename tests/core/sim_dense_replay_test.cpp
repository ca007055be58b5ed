#include "core/sim/dense_replay.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <string>

#include "core/band.h"
#include "core/obstacle_index.h"
#include "core/replay.h"
#include "core/sim/scenario.h"
#include "core/sim/sim_radio.h"
#include "core/sim/sim_world.h"
#include "core/site.h"

namespace rttloc::core {
namespace {

std::string Write(const SimWorld& world, const DenseReplayOptions& options) {
  std::ostringstream out;
  auto stats = WriteDenseReplay(world, options, out);
  EXPECT_TRUE(stats.has_value()) << stats.error().ToString();
  return out.str();
}

DenseReplayOptions Options(double seconds, uint64_t seed = 1, int walk = 1) {
  DenseReplayOptions options;
  options.seconds = seconds;
  options.seed = seed;
  options.walk = walk;
  options.site_file = "boxstore.site.json";
  return options;
}

class BoxStoreReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new SimWorld(MakeBoxStore(), 1);
    text_ = new std::string(Write(*world_, Options(30.0)));
    auto parsed = ParseReplay(*text_, "boxstore-1.replay.jsonl");
    parse_error_ = new std::string(parsed ? "" : parsed.error().ToString());
    replay_ = new Replay(parsed ? *parsed : Replay{});
  }
  static void TearDownTestSuite() {
    delete world_;
    delete text_;
    delete parse_error_;
    delete replay_;
  }
  static SimWorld* world_;
  static std::string* text_;
  static std::string* parse_error_;
  static Replay* replay_;
};
SimWorld* BoxStoreReplay::world_ = nullptr;
std::string* BoxStoreReplay::text_ = nullptr;
std::string* BoxStoreReplay::parse_error_ = nullptr;
Replay* BoxStoreReplay::replay_ = nullptr;

TEST_F(BoxStoreReplay, ParsesAndNamesItsSiteWhichAlsoParses) {
  ASSERT_TRUE(parse_error_->empty()) << *parse_error_;
  EXPECT_EQ(replay_->header.site, "boxstore.site.json");
  EXPECT_NE(replay_->header.source.find("not recorded data"), std::string::npos);
  auto site = ParseSite(SiteToJson(world_->scenario().site), "boxstore.site.json");
  ASSERT_TRUE(site.has_value()) << site.error().ToString();
}

TEST_F(BoxStoreReplay, RangeEventsEveryQuarterSecondWithTruthAndScansEveryThreeSeconds) {
  ASSERT_TRUE(parse_error_->empty()) << *parse_error_;
  const Replay& replay = *replay_;
  ASSERT_EQ(replay.ranges.size(), 120u);
  ASSERT_EQ(replay.truth.size(), 120u);
  for (size_t k = 0; k < replay.ranges.size(); ++k) {
    EXPECT_DOUBLE_EQ(replay.ranges[k].t_s, 0.25 * (k + 1));
    EXPECT_DOUBLE_EQ(replay.truth[k].t_s, replay.ranges[k].t_s);
    EXPECT_NEAR(replay.truth[k].position.z(), 1.2, 1e-9);
    EXPECT_EQ(replay.truth[k].level, 0);
  }
  ASSERT_GE(replay.scans.size(), 9u);
  ASSERT_LE(replay.scans.size(), 13u);
  EXPECT_DOUBLE_EQ(replay.scans[0].t_s, 0.0);
  for (size_t k = 1; k < replay.scans.size(); ++k) {
    const double gap_s = replay.scans[k].t_s - replay.scans[k - 1].t_s;
    EXPECT_GE(gap_s, 2.5 - 1e-6);
    EXPECT_LE(gap_s, 3.5 + 1e-6);
    EXPECT_FALSE(replay.scans[k].bss.empty());
  }
}

TEST_F(BoxStoreReplay, ResultsAreDenseSuccessfulAndNeverOnDfs) {
  ASSERT_TRUE(parse_error_->empty()) << *parse_error_;
  const Replay& replay = *replay_;
  const ObstacleIndex index(world_->scenario().site, 0);
  for (size_t k = 0; k < replay.ranges.size(); ++k) {
    const Eigen::Vector2d xy = replay.truth[k].position.head<2>();
    EXPECT_FALSE(index.InsideObstacle(xy));
    std::set<MacAddress> seen;
    for (const RangeResult& result : replay.ranges[k].results) {
      EXPECT_EQ(result.status, RangeStatus::kSuccess);
      EXPECT_EQ(result.mode, RangingMode::kOneSided);
      EXPECT_FALSE(IsDfs(*SubBandFromFrequency(result.freq_mhz))) << result.freq_mhz;
      EXPECT_EQ(result.attempts, 2);
      EXPECT_GE(result.successes, 1);
      EXPECT_LE(result.successes, 2);
      EXPECT_EQ(result.bw_mhz, 20);
      EXPECT_TRUE(result.dist_sd_m.has_value());
      EXPECT_TRUE(result.rssi_dbm.has_value());
      EXPECT_GT(result.dist_m, 400.0);  // offsets included
      EXPECT_TRUE(seen.insert(result.bssid).second);
    }
    // Every non-DFS radio within 15 m answers a two-attempt burst (and all its BSSIDs with it).
    for (size_t ap = 0; ap < world_->scenario().aps.size(); ++ap) {
      for (size_t r = 0; r < 2; ++r) {
        const ApRadio& radio = world_->scenario().aps[ap].radios[r];
        if (IsDfs(*SubBandFromFrequency(radio.freq_mhz))) continue;
        if (world_->Link(static_cast<int>(ap), static_cast<int>(r), xy).distance_m > 15.0) continue;
        for (int slot : radio.bssids) {
          EXPECT_EQ(seen.count(world_->scenario().site.aps[ap].bssids[slot]), 1u);
        }
      }
    }
  }
}

TEST_F(BoxStoreReplay, AFiveMinuteWalkStaysUnderTwentyMegabytes) {
  // Size grows linearly with the walk's length: 30 s here.
  EXPECT_LT(text_->size() * 10, 20u * 1000 * 1000);
  EXPECT_GT(text_->size() * 10, 5u * 1000 * 1000) << "dense: many results per event";
}

TEST_F(BoxStoreReplay, TruthFollowsTheSameWalkAsTheSimRadio) {
  ASSERT_TRUE(parse_error_->empty()) << *parse_error_;
  const Replay& replay = *replay_;
  SimRadioOptions options;
  options.seed = 1;
  options.walk = 1;
  SimRadio radio(MakeBoxStore(), options);
  for (const TruthEvent& truth : replay.truth) {
    const auto live = radio.TruthAt(truth.t_s);
    ASSERT_TRUE(live.has_value());
    EXPECT_LT((live->position - truth.position).norm(), 0.002) << truth.t_s;
  }
}

TEST(SimDenseReplayTest, SameSeedGivesIdenticalOutputOtherSeedsAndWalksDiffer) {
  const SimWorld world(MakeBoxStore(), 1);
  const std::string a = Write(world, Options(5.0, 1, 1));
  EXPECT_EQ(a, Write(world, Options(5.0, 1, 1)));
  EXPECT_NE(a, Write(world, Options(5.0, 1, 2)));
  const SimWorld other(MakeBoxStore(), 2);
  EXPECT_NE(a, Write(other, Options(5.0, 2, 1)));
}

TEST(SimDenseReplayTest, TwoSidedReplaysCarryTwoSidedResultsAndResponderScans) {
  const SimWorld world(*MakeScenario("boxstore", {.bw_mhz = 80}), 1);
  DenseReplayOptions options = Options(5.0);
  options.mode = RangingMode::kTwoSided;
  const Replay replay = *ParseReplay(Write(world, options), "r");
  ASSERT_FALSE(replay.ranges.empty());
  int wide = 0;
  for (const RangeEvent& event : replay.ranges) {
    for (const RangeResult& result : event.results) {
      EXPECT_EQ(result.mode, RangingMode::kTwoSided);
      EXPECT_LT(result.dist_m, 200.0);  // small offsets only
      wide += result.bw_mhz == 80;
    }
  }
  EXPECT_GT(wide, 0);
  for (const ScanBss& bss : replay.scans[0].bss) EXPECT_TRUE(bss.ftm_responder);
}

TEST(SimDenseReplayTest, HotelReplayParses) {
  const SimWorld world(MakeHotel(), 1);
  DenseReplayOptions options = Options(5.0);
  options.site_file = "hotel.site.json";
  auto replay = ParseReplay(Write(world, options), "hotel-1.replay.jsonl");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  EXPECT_EQ(replay->ranges.size(), 20u);
  EXPECT_FALSE(replay->ranges[0].results.empty());
}

TEST(SimDenseReplayTest, RejectsBadOptions) {
  const SimWorld world(MakeBoxStore(), 1);
  std::ostringstream out;
  DenseReplayOptions options = Options(0.0);
  EXPECT_FALSE(WriteDenseReplay(world, options, out).has_value());
  options = Options(5.0);
  options.burst_size = 0;
  EXPECT_FALSE(WriteDenseReplay(world, options, out).has_value());
  options = Options(5.0);
  options.walk = 0;
  auto result = WriteDenseReplay(world, options, out);
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().code, ErrorCode::kInvalidArgument);
}

TEST(SimDenseReplayTest, KnownPointStopsAreDistinctKnownPointsChosenBySeed) {
  const Scenario scenario = MakeBoxStore();
  const auto stops = KnownPointStops(scenario, 20, 7, 3.0);
  ASSERT_EQ(stops.size(), 20u);
  std::set<std::pair<double, double>> seen;
  for (const SurveyStop& stop : stops) {
    EXPECT_TRUE(seen.insert({stop.xy.x(), stop.xy.y()}).second);
    EXPECT_EQ(stop.at_ap, -1);
    EXPECT_DOUBLE_EQ(stop.dwell_s, 3.0);
    EXPECT_DOUBLE_EQ(stop.height_m, scenario.device_height_m);
    bool known = false;
    for (const KnownPoint& point : scenario.site.known_points) known |= point.position == stop.xy;
    EXPECT_TRUE(known);
  }
  const auto again = KnownPointStops(scenario, 20, 7, 3.0);
  const auto other = KnownPointStops(scenario, 20, 8, 3.0);
  bool same = true, differs = false;
  for (size_t i = 0; i < stops.size(); ++i) {
    same &= again[i].xy == stops[i].xy;
    differs |= other[i].xy != stops[i].xy;
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differs);
  EXPECT_EQ(KnownPointStops(scenario, 100000, 1, 1.0).size(), scenario.site.known_points.size());
}

TEST(SimDenseReplayTest, ASurveyHoldsTheDeviceAtEachStopAndNeverRangesTheApItStandsAt) {
  const SimWorld world(MakeBoxStore(), 1);
  DenseReplayOptions options = Options(1.0);
  options.stops = ApStops(world.scenario(), 2.0);
  ASSERT_EQ(options.stops.size(), world.scenario().site.aps.size());
  auto replay = ParseReplay(Write(world, options), "boxstore-ap-to-ap.replay.jsonl");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  ASSERT_EQ(replay->ranges.size(), 8 * options.stops.size());  // 2 s at 4 Hz each
  size_t results = 0;
  for (size_t k = 0; k < replay->ranges.size(); ++k) {
    const SurveyStop& stop = options.stops[k / 8];
    const SiteAp& at = world.scenario().site.aps[stop.at_ap];
    EXPECT_EQ(replay->truth[k].position.head<2>(), stop.xy);
    EXPECT_TRUE(replay->truth[k].has_z);
    EXPECT_DOUBLE_EQ(replay->truth[k].position.z(), at.position.z());
    for (const RangeResult& result : replay->ranges[k].results) {
      EXPECT_EQ(std::find(at.bssids.begin(), at.bssids.end(), result.bssid), at.bssids.end());
      ++results;
    }
  }
  EXPECT_GT(results, 100u);
  options.stops[3].dwell_s = 0.0;
  std::ostringstream out;
  EXPECT_FALSE(WriteDenseReplay(world, options, out).has_value());
}

}  // namespace
}  // namespace rttloc::core
