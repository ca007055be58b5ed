#include "core/sim/walker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/obstacle_index.h"
#include "core/sim/scenario.h"

namespace rttloc::core {
namespace {

double DistanceToGraph(const WalkGraph& graph, const Eigen::Vector2d& p) {
  double best = INFINITY;
  for (const LineSegment& edge : graph.Edges()) {
    best = std::min(best, DistanceToSegment(p, edge.from, edge.to));
  }
  return best;
}

TEST(SimWalkerTest, BuildWalkGraphSplitsLinesAtCrossingsAndTJunctions) {
  // A plus sign: one crossing, four arms.
  const WalkGraph plus = BuildWalkGraph({{{0, 5}, {10, 5}}, {{5, 0}, {5, 10}}});
  EXPECT_EQ(plus.nodes.size(), 5u);
  EXPECT_EQ(plus.EdgeCount(), 4u);
  // A T: the stem ends on the bar.
  const WalkGraph tee = BuildWalkGraph({{{0, 10}, {10, 10}}, {{5, 0}, {5, 10}}});
  EXPECT_EQ(tee.nodes.size(), 4u);
  EXPECT_EQ(tee.EdgeCount(), 3u);
  // Two lines that do not meet stay apart.
  const WalkGraph apart = BuildWalkGraph({{{0, 0}, {10, 0}}, {{0, 5}, {10, 5}}});
  EXPECT_EQ(apart.nodes.size(), 4u);
  EXPECT_EQ(apart.EdgeCount(), 2u);
}

// A two-hour walk through the box store, sampled at the ranging rate.
class BoxStoreWalk : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new Scenario(MakeBoxStore());
    Walker walker(scenario_->walk_graph, scenario_->walker, 42);
    positions_ = new std::vector<Eigen::Vector2d>();
    for (int k = 0; k <= kSamples; ++k) positions_->push_back(walker.PositionAt(k * kStepS));
  }
  static void TearDownTestSuite() {
    delete scenario_;
    delete positions_;
  }
  static constexpr double kStepS = 0.25;
  static constexpr int kSamples = 2 * 3600 * 4;
  static Scenario* scenario_;
  static std::vector<Eigen::Vector2d>* positions_;
};
Scenario* BoxStoreWalk::scenario_ = nullptr;
std::vector<Eigen::Vector2d>* BoxStoreWalk::positions_ = nullptr;

TEST_F(BoxStoreWalk, WalkerNeverEntersAnObstacleAndStaysOnTheAisles) {
  const ObstacleIndex index(scenario_->site, 0);
  for (size_t k = 0; k < positions_->size(); k += 3) {
    const Eigen::Vector2d& p = (*positions_)[k];
    ASSERT_FALSE(index.InsideObstacle(p)) << "t=" << k * kStepS << " at " << p.transpose();
    ASSERT_LT(DistanceToGraph(scenario_->walk_graph, p), 1e-6) << "t=" << k * kStepS;
  }
}

TEST_F(BoxStoreWalk, WalkerMovesAtAboutOneMetrePerSecondWithOccasionalStops) {
  std::vector<double> moving_speeds;
  int stopped = 0;
  double path_m = 0.0;
  for (size_t k = 1; k < positions_->size(); ++k) {
    const double step_m = ((*positions_)[k] - (*positions_)[k - 1]).norm();
    path_m += step_m;
    if (step_m < 1e-9) {
      ++stopped;
    } else if (step_m > 0.2) {  // not a step that starts or ends a stop, or cuts a corner
      moving_speeds.push_back(step_m / kStepS);
    }
  }
  std::sort(moving_speeds.begin(), moving_speeds.end());
  const double median_mps = moving_speeds[moving_speeds.size() / 2];
  EXPECT_NEAR(median_mps, 1.0, 0.05);
  EXPECT_GE(moving_speeds.front(), 0.8);
  EXPECT_LE(moving_speeds.back(), 1.13);
  const double stopped_fraction = static_cast<double>(stopped) / positions_->size();
  EXPECT_GT(stopped_fraction, 0.03);
  EXPECT_LT(stopped_fraction, 0.25);
  const double average_mps = path_m / (kSamples * kStepS);
  EXPECT_GT(average_mps, 0.75);
  EXPECT_LT(average_mps, 1.0);
}

TEST_F(BoxStoreWalk, WalkerNeverTurnsStraightBack) {
  // The box store has no dead ends, so a reversal could only be an immediate backtrack.
  Eigen::Vector2d last_direction = Eigen::Vector2d::Zero();
  int reversals = 0;
  for (size_t k = 1; k < positions_->size(); ++k) {
    const Eigen::Vector2d step = (*positions_)[k] - (*positions_)[k - 1];
    if (step.norm() < 0.05) continue;
    const Eigen::Vector2d direction = step.normalized();
    if (last_direction.dot(direction) < -0.9) ++reversals;
    last_direction = direction;
  }
  EXPECT_EQ(reversals, 0);
}

TEST_F(BoxStoreWalk, WalkerCoversMuchOfTheStore) {
  // Random choices at junctions take it round the whole store in two hours.
  int cells[9][11] = {};
  for (const Eigen::Vector2d& p : *positions_) {
    ++cells[std::clamp(static_cast<int>(p.x() / 10), 0, 8)]
           [std::clamp(static_cast<int>(p.y() / 10), 0, 10)];
  }
  int visited = 0;
  for (const auto& column : cells) {
    for (int count : column) visited += count > 0;
  }
  EXPECT_GE(visited, 80);  // of 99 10 x 10 m cells
}

TEST(SimWalkerTest, PositionsDependOnTheSeedOnlyNotOnTheQueryOrder) {
  const Scenario store = MakeBoxStore();
  Walker forward(store.walk_graph, store.walker, 7);
  Walker backward(store.walk_graph, store.walker, 7);
  Walker other(store.walk_graph, store.walker, 8);
  std::vector<Eigen::Vector2d> a;
  for (int k = 0; k <= 400; ++k) a.push_back(forward.PositionAt(k * 1.5));
  int differ = 0;
  for (int k = 400; k >= 0; --k) {
    EXPECT_EQ(backward.PositionAt(k * 1.5), a[k]) << k;
    differ += (other.PositionAt(k * 1.5) - a[k]).norm() > 1.0;
  }
  EXPECT_GT(differ, 300);
}

TEST(SimWalkerTest, WalkStartsAtTheStartTimeAndForgetsOldLegs) {
  const Scenario store = MakeBoxStore();
  Walker walker(store.walk_graph, store.walker, 3, 1000.0);
  const Eigen::Vector2d start = walker.PositionAt(0.0);
  EXPECT_EQ(walker.PositionAt(999.0), start);
  EXPECT_EQ(walker.PositionAt(1000.0), start);
  EXPECT_GT((walker.PositionAt(1100.0) - start).norm(), 0.0);
  // A node of the graph.
  EXPECT_NE(std::find(store.walk_graph.nodes.begin(), store.walk_graph.nodes.end(), start),
            store.walk_graph.nodes.end());
  walker.PositionAt(5000.0);
  walker.ForgetBefore(4000.0);
  EXPECT_GT(walker.EarliestKnownS(), 3900.0);
  EXPECT_LE(walker.EarliestKnownS(), 4000.0);
}

}  // namespace
}  // namespace rttloc::core
