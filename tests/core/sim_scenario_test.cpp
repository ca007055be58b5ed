#include "core/sim/scenario.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <set>

#include "core/band.h"
#include "core/obstacle_index.h"
#include "core/offsets.h"
#include "core/site.h"

namespace rttloc::core {
namespace {

std::optional<SubBand> SubBandOf(const ApRadio& radio) {
  return SubBandFromFrequency(radio.freq_mhz);
}

bool Connected(const WalkGraph& graph) {
  if (graph.nodes.empty()) return false;
  std::vector<bool> seen(graph.nodes.size(), false);
  std::queue<int> queue;
  queue.push(0);
  seen[0] = true;
  size_t count = 1;
  while (!queue.empty()) {
    const int node = queue.front();
    queue.pop();
    for (int next : graph.neighbours[node]) {
      if (!seen[next]) {
        seen[next] = true;
        ++count;
        queue.push(next);
      }
    }
  }
  return count == graph.nodes.size();
}

// Smallest distance from the walk graph's edges (sampled every 0.25 m) to a wall or obstacle.
double WalkClearanceM(const Scenario& scenario) {
  const ObstacleIndex index(scenario.site, 0);
  double clearance = INFINITY;
  for (const LineSegment& edge : scenario.walk_graph.Edges()) {
    const int steps = std::max(1, static_cast<int>((edge.to - edge.from).norm() / 0.25));
    for (int k = 0; k <= steps; ++k) {
      clearance =
          std::min(clearance, index.ClearanceM(edge.from + (edge.to - edge.from) * k / steps));
    }
  }
  return clearance;
}

TEST(SimScenarioTest, BoxStoreHasThePapersFloorAndTwentyInteriorApsAt6p5m) {
  const Scenario store = MakeBoxStore();
  EXPECT_EQ(store.name, "boxstore");
  EXPECT_EQ(store.site.bounds_min, Eigen::Vector2d(0, 0));
  EXPECT_EQ(store.site.bounds_max, Eigen::Vector2d(82, 107));
  ASSERT_EQ(store.site.floors.size(), 1u);
  ASSERT_EQ(store.aps.size(), store.site.aps.size());
  int interior = 0;
  for (size_t i = 0; i < store.aps.size(); ++i) {
    const Eigen::Vector3d& p = store.site.aps[i].position;
    const bool inside = p.x() > 0 && p.x() < 82 && p.y() > 0 && p.y() < 107;
    EXPECT_EQ(inside, store.aps[i].interior) << store.site.aps[i].id;
    if (store.aps[i].interior) {
      ++interior;
      EXPECT_DOUBLE_EQ(p.z(), 6.5) << store.site.aps[i].id;
    }
  }
  EXPECT_EQ(interior, 20);
  EXPECT_LE(store.aps.size(), 22u);
  EXPECT_DOUBLE_EQ(store.device_height_m, 1.2);
  int shelves = 0;
  for (const Obstacle& obstacle : store.site.obstacles) shelves += obstacle.kind == "shelf";
  EXPECT_GE(shelves, 30);
}

TEST(SimScenarioTest, BoxStoreApLayoutIsNotARegularLattice) {
  const Scenario store = MakeBoxStore();
  std::set<double> xs, ys;
  int front = 0, back = 0;
  double nearest_min_m = INFINITY, nearest_max_m = 0.0;
  for (size_t i = 0; i < store.aps.size(); ++i) {
    if (!store.aps[i].interior) continue;
    const Eigen::Vector3d& p = store.site.aps[i].position;
    xs.insert(p.x());
    ys.insert(p.y());
    (p.y() < 53.5 ? front : back) += 1;
    double nearest_m = INFINITY;
    for (size_t j = 0; j < store.aps.size(); ++j) {
      if (j != i && store.aps[j].interior) {
        nearest_m = std::min(nearest_m, (store.site.aps[j].position - p).norm());
      }
    }
    nearest_min_m = std::min(nearest_min_m, nearest_m);
    nearest_max_m = std::max(nearest_max_m, nearest_m);
  }
  EXPECT_GE(xs.size(), 12u);
  EXPECT_GE(ys.size(), 12u);
  EXPECT_GE(nearest_max_m, 1.5 * nearest_min_m) << "a lattice has one nearest-neighbour distance";
  EXPECT_GE(front, back + 2) << "denser in the front half";
}

TEST(SimScenarioTest, BoxStoreHas278KnownPointsNoneUnderAnObstacle) {
  const Scenario store = MakeBoxStore();
  const ObstacleIndex index(store.site, 0);
  ASSERT_EQ(store.site.known_points.size(), 278u);
  std::set<std::string> ids;
  for (const KnownPoint& point : store.site.known_points) {
    ids.insert(point.id);
    EXPECT_FALSE(index.InsideObstacle(point.position)) << point.id;
    EXPECT_GT(point.position.x(), 0);
    EXPECT_LT(point.position.x(), 82);
    EXPECT_GT(point.position.y(), 0);
    EXPECT_LT(point.position.y(), 107);
  }
  EXPECT_EQ(ids.size(), 278u);
  EXPECT_EQ(store.site.known_points.front().id, "p001");
  EXPECT_EQ(store.site.known_points.back().id, "p278");
}

TEST(SimScenarioTest, MostInteriorApsShareOneOuiAndTheOthersHaveOtherOuis) {
  const Scenario store = MakeBoxStore();
  std::map<Oui, int> interior_ouis;
  std::set<Oui> outside_ouis;
  for (const ScenarioAp& ap : store.aps) {
    if (ap.interior) {
      ++interior_ouis[ap.oui];
    } else {
      outside_ouis.insert(ap.oui);
    }
  }
  ASSERT_EQ(interior_ouis.size(), 2u);
  std::vector<int> counts;
  for (const auto& [oui, count] : interior_ouis) counts.push_back(count);
  std::sort(counts.begin(), counts.end());
  EXPECT_EQ(counts, (std::vector<int>{3, 17}));
  for (const Oui& oui : outside_ouis) EXPECT_EQ(interior_ouis.count(oui), 0u);
  // Every BSSID carries its AP's OUI.
  for (size_t i = 0; i < store.aps.size(); ++i) {
    for (const MacAddress& bssid : store.site.aps[i].bssids)
      EXPECT_EQ(bssid.oui(), store.aps[i].oui);
  }
}

TEST(SimScenarioTest, EveryApHasBothBandsWithSeveralBssidsAndAThirdAreOnDfs) {
  const Scenario store = MakeBoxStore();
  int dfs = 0, low = 0, high = 0, interior = 0;
  for (const ScenarioAp& ap : store.aps) {
    ASSERT_EQ(ap.radios.size(), 2u);
    EXPECT_EQ(ap.radios[0].family, BandFamily::k2g4);
    EXPECT_EQ(ap.radios[1].family, BandFamily::k5g);
    EXPECT_TRUE(ap.radios[0].channel == 1 || ap.radios[0].channel == 6 ||
                ap.radios[0].channel == 11);
    for (const ApRadio& radio : ap.radios) {
      EXPECT_GE(radio.bssids.size(), 2u);
      EXPECT_LE(radio.bssids.size(), 3u);
      ASSERT_TRUE(SubBandOf(radio).has_value()) << radio.freq_mhz;
    }
    if (!ap.interior) continue;
    ++interior;
    const SubBand band = *SubBandOf(ap.radios[1]);
    dfs += band == SubBand::k5gDfs;
    low += band == SubBand::k5gLow;
    high += band == SubBand::k5gHigh;
  }
  EXPECT_EQ(interior, 20);
  EXPECT_GE(dfs, 6);
  EXPECT_LE(dfs, 8);
  EXPECT_GE(low, 4);
  EXPECT_GE(high, 4);
}

TEST(SimScenarioTest, OffsetsCoverEveryRadioAndLieWhereThePaperSays) {
  for (const std::string& name : ScenarioNames()) {
    const Scenario scenario = *MakeScenario(name);
    const OffsetTable table(scenario.site.offsets);
    for (const ScenarioAp& ap : scenario.aps) {
      for (const ApRadio& radio : ap.radios) {
        const SubBand band = *SubBandOf(radio);
        const auto one = table.Find({ap.oui, band, RangingMode::kOneSided});
        const auto two = table.Find({ap.oui, band, RangingMode::kTwoSided});
        ASSERT_TRUE(one && two) << name << " " << ap.oui.ToString() << " " << SubBandName(band);
        const bool non_standard = *one < 1000.0;
        if (non_standard) {
          EXPECT_GE(*one, 400.0);
          EXPECT_LE(*one, 500.0);
        } else {
          EXPECT_GE(*one, kSifsOffsetM);
          EXPECT_LE(*one, 2750.0);
        }
        EXPECT_GE(*two, -1.5);
        EXPECT_LE(*two, 2.5);
      }
      // The two bands' offsets differ (Horn 2022 sec. 9).
      const auto a = table.Find({ap.oui, *SubBandOf(ap.radios[0]), RangingMode::kOneSided});
      const auto b = table.Find({ap.oui, *SubBandOf(ap.radios[1]), RangingMode::kOneSided});
      EXPECT_GT(std::fabs(*a - *b), 5.0);
    }
  }
  // Exactly one OUI in the box store has the non-standard ~450 m offset.
  const Scenario store = MakeBoxStore();
  std::set<Oui> odd;
  for (const OffsetEntry& entry : store.site.offsets) {
    if (entry.key.mode == RangingMode::kOneSided && entry.offset_m < 1000)
      odd.insert(entry.key.oui);
  }
  EXPECT_EQ(odd.size(), 1u);
}

TEST(SimScenarioTest, ScenarioSitesRoundTripThroughTheSiteFormat) {
  for (const std::string& name : ScenarioNames()) {
    const Scenario scenario = *MakeScenario(name);
    auto parsed = ParseSite(SiteToJson(scenario.site), name + ".site.json");
    ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
    EXPECT_EQ(parsed->aps.size(), scenario.site.aps.size());
    EXPECT_EQ(parsed->obstacles.size(), scenario.site.obstacles.size());
    EXPECT_EQ(parsed->offsets.size(), scenario.site.offsets.size());
    EXPECT_EQ(parsed->known_points.size(), scenario.site.known_points.size());
  }
}

TEST(SimScenarioTest, WalkGraphsAreConnectedAndKeepClearOfObstaclesAndWalls) {
  for (const std::string& name : ScenarioNames()) {
    const Scenario scenario = *MakeScenario(name);
    EXPECT_TRUE(Connected(scenario.walk_graph)) << name;
    EXPECT_GE(WalkClearanceM(scenario), 1.0) << name;
    const ObstacleIndex index(scenario.site, 0);
    for (const LineSegment& edge : scenario.walk_graph.Edges()) {
      EXPECT_FALSE(index.PathBlocked(edge.from, edge.to)) << name;
    }
  }
  // The box store's aisles have no dead ends: every junction offers a way on.
  for (const auto& neighbours : MakeBoxStore().walk_graph.neighbours) {
    EXPECT_GE(neighbours.size(), 2u);
  }
}

TEST(SimScenarioTest, HotelHasEightBuildingsHoldingTwentyFiveApsSparseInTheUpperRight) {
  const Scenario hotel = MakeHotel();
  EXPECT_EQ(hotel.site.bounds_max, Eigen::Vector2d(108, 182));
  int buildings = 0;
  for (const Obstacle& obstacle : hotel.site.obstacles) buildings += obstacle.kind == "building";
  EXPECT_EQ(buildings, 8);
  ASSERT_EQ(hotel.site.aps.size(), 25u);
  std::set<Oui> ouis;
  int quadrant[2][2] = {{0, 0}, {0, 0}};
  for (size_t i = 0; i < hotel.site.aps.size(); ++i) {
    const Eigen::Vector2d xy = hotel.site.aps[i].position.head<2>();
    bool in_building = false;
    for (const Obstacle& obstacle : hotel.site.obstacles) {
      in_building |= PointInPolygon(xy, obstacle.polygon);
    }
    EXPECT_TRUE(in_building) << hotel.site.aps[i].id;
    ouis.insert(hotel.aps[i].oui);
    ++quadrant[xy.x() > 54][xy.y() > 91];
  }
  EXPECT_GE(ouis.size(), 2u);
  EXPECT_LE(quadrant[1][1], 2);  // upper right
  EXPECT_GE(quadrant[0][0], 8);
  EXPECT_GE(quadrant[1][0], 8);
}

TEST(SimScenarioTest, EveryHotelPathFromAnApToTheWalkCrossesABuildingWall) {
  const Scenario hotel = MakeHotel();
  const ObstacleIndex index(hotel.site, 0);
  int checked = 0;
  for (const LineSegment& edge : hotel.walk_graph.Edges()) {
    for (double f : {0.0, 0.5}) {
      const Eigen::Vector2d walker = edge.from + f * (edge.to - edge.from);
      for (const SiteAp& ap : hotel.site.aps) {
        const Crossings crossings = index.Cross(ap.position.head<2>(), walker);
        int edges = 0;
        for (int n : crossings.obstacle_edges) edges += n;
        EXPECT_GE(edges, 1);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(SimScenarioTest, BandwidthOptionWidensFiveGigahertzRadiosWhereTheChannelAllows) {
  const Scenario store = *MakeScenario("boxstore", {.bw_mhz = 80});
  for (const ScenarioAp& ap : store.aps) {
    EXPECT_EQ(ap.radios[0].bw_mhz, 20);
    EXPECT_EQ(ap.radios[1].bw_mhz, ap.radios[1].channel == 165 ? 20 : 80);
  }
  EXPECT_EQ(MakeBoxStore().aps[0].radios[1].bw_mhz, 20);
}

TEST(SimScenarioTest, MakeScenarioRejectsUnknownNamesAndBandwidths) {
  auto unknown = MakeScenario("mall");
  ASSERT_FALSE(unknown.has_value());
  EXPECT_NE(unknown.error().message.find("mall"), std::string::npos);
  auto bad_bw = MakeScenario("boxstore", {.bw_mhz = 30});
  ASSERT_FALSE(bad_bw.has_value());
  EXPECT_EQ(bad_bw.error().code, ErrorCode::kInvalidArgument);
}

TEST(SimScenarioTest, ChannelFrequencies) {
  EXPECT_EQ(ChannelFrequencyMhz(BandFamily::k2g4, 1), 2412);
  EXPECT_EQ(ChannelFrequencyMhz(BandFamily::k2g4, 11), 2462);
  EXPECT_EQ(ChannelFrequencyMhz(BandFamily::k5g, 36), 5180);
  EXPECT_EQ(ChannelFrequencyMhz(BandFamily::k5g, 165), 5825);
}

}  // namespace
}  // namespace rttloc::core
