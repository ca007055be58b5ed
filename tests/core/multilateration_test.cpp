#include "core/multilateration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace rttloc::core {
namespace {

std::vector<RangeObservation> ExactRanges(const std::vector<Eigen::Vector3d>& aps,
                                          const Eigen::Vector2d& device, double device_z_m,
                                          double sigma_m = 1.0) {
  std::vector<RangeObservation> observations;
  for (const Eigen::Vector3d& ap : aps) {
    const Eigen::Vector3d d = Eigen::Vector3d(device.x(), device.y(), device_z_m) - ap;
    observations.push_back({ap, d.norm(), sigma_m});
  }
  return observations;
}

const std::vector<Eigen::Vector3d> kStoreAps = {{0, 0, 6.5},  {40, 0, 6.5},  {40, 30, 6.5},
                                                {0, 30, 6.5}, {20, 15, 6.5}, {10, 25, 6.5}};

MultilaterationOptions Options(RobustLoss loss, double device_z_m = 1.2) {
  MultilaterationOptions options;
  options.loss = loss;
  options.device_z_m = device_z_m;
  return options;
}

TEST(MultilaterationTest, NoiselessPlanarRangesRecoverThePositionTo1e6) {
  const std::vector<Eigen::Vector3d> aps = {{0, 0, 0}, {10, 0, 0}, {0, 8, 0}};
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kSoftL1}) {
    for (const Eigen::Vector2d& truth :
         {Eigen::Vector2d(3.0, 4.0), Eigen::Vector2d(7.5, 1.25), Eigen::Vector2d(-2.0, 6.0)}) {
      auto fix = Multilaterate(ExactRanges(aps, truth, 0.0), std::nullopt, Options(loss, 0.0));
      ASSERT_TRUE(fix.has_value()) << fix.error().ToString();
      EXPECT_NEAR((fix->position_m - truth).norm(), 0.0, 1e-6) << RobustLossName(loss);
      EXPECT_LT(fix->rms_residual_m, 1e-6);
      EXPECT_EQ(fix->used, 3);
      EXPECT_EQ(fix->inliers, 3);
    }
  }
}

TEST(MultilaterationTest, NoiselessRangesWithApHeightsRecoverThePositionTo1e6) {
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kSoftL1}) {
    for (const Eigen::Vector2d& truth :
         {Eigen::Vector2d(12.3, 7.7), Eigen::Vector2d(33.0, 28.0), Eigen::Vector2d(0.5, 15.0)}) {
      auto fix = Multilaterate(ExactRanges(kStoreAps, truth, 1.2), std::nullopt, Options(loss));
      ASSERT_TRUE(fix.has_value()) << fix.error().ToString();
      EXPECT_NEAR((fix->position_m - truth).norm(), 0.0, 1e-6) << RobustLossName(loss);
    }
  }
}

TEST(MultilaterationTest, TheDeviceHeightMattersInTheSolve) {
  const Eigen::Vector2d truth(12.0, 9.0);
  const auto observations = ExactRanges(kStoreAps, truth, 1.2);
  // Solving at the wrong height (on the floor) reads every range as too long: the fix is off.
  auto wrong = Multilaterate(observations, std::nullopt, Options(RobustLoss::kNone, 0.0));
  ASSERT_TRUE(wrong.has_value());
  EXPECT_GT(wrong->rms_residual_m, 1e-3);
  auto right = Multilaterate(observations, std::nullopt, Options(RobustLoss::kNone, 1.2));
  ASSERT_TRUE(right.has_value());
  EXPECT_LT(right->rms_residual_m, 1e-9);
}

TEST(MultilaterationTest, RobustLossesResistOneGrossOutlierThatMovesPlainLeastSquares) {
  const Eigen::Vector2d truth(14.0, 11.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.3);
  auto observations = ExactRanges(kStoreAps, truth, 1.2, 0.5);
  for (RangeObservation& o : observations) o.range_m += noise(rng);
  observations[1].range_m += 20.0;  // a reflection: far too long

  auto plain = Multilaterate(observations, std::nullopt, Options(RobustLoss::kNone));
  ASSERT_TRUE(plain.has_value());
  const double plain_error_m = (plain->position_m - truth).norm();
  EXPECT_GT(plain_error_m, 3.0);
  for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kSoftL1}) {
    auto robust = Multilaterate(observations, std::nullopt, Options(loss));
    ASSERT_TRUE(robust.has_value());
    const double robust_error_m = (robust->position_m - truth).norm();
    EXPECT_LT(robust_error_m, 0.5) << RobustLossName(loss);
    EXPECT_LT(robust_error_m, plain_error_m / 5.0) << RobustLossName(loss);
    // The outlier's residual stays large while the others fit: it is flagged, not absorbed.
    EXPECT_EQ(robust->inliers, 5) << RobustLossName(loss);
  }
}

// F of the header with Huber's loss, for checking a fix against brute force.
double HuberCost(const std::vector<RangeObservation>& observations, const Eigen::Vector2d& p,
                 double device_z_m, double k) {
  double cost = 0.0;
  for (const RangeObservation& o : observations) {
    const double d = (Eigen::Vector3d(p.x(), p.y(), device_z_m) - o.ap_position_m).norm();
    const double z = std::fabs(d - o.range_m) / o.sigma_m;
    cost += z <= k ? 0.5 * z * z : k * z - 0.5 * k * k;
  }
  return cost;
}

TEST(MultilaterationTest, SolutionStaysInsideTheBoundsAndIsTheBestPointThere) {
  const Eigen::Vector2d truth(30.0, 20.0);
  MultilaterationOptions options = Options(RobustLoss::kHuber);
  options.bounds_min = Eigen::Vector2d(0.0, 0.0);
  options.bounds_max = Eigen::Vector2d(25.0, 18.0);
  const auto observations = ExactRanges(kStoreAps, truth, 1.2);
  auto fix = Multilaterate(observations, std::nullopt, options);
  ASSERT_TRUE(fix.has_value()) << fix.error().ToString();
  EXPECT_LE(fix->position_m.x(), 25.0);
  EXPECT_LE(fix->position_m.y(), 18.0);
  EXPECT_GE(fix->position_m.minCoeff(), 0.0);
  EXPECT_NEAR(fix->cost, HuberCost(observations, fix->position_m, 1.2, 1.0), 1e-9);
  // No point of a 5 cm grid over the box does better.
  double grid_best = std::numeric_limits<double>::infinity();
  for (double x = 0.0; x <= 25.0 + 1e-9; x += 0.05) {
    for (double y = 0.0; y <= 18.0 + 1e-9; y += 0.05) {
      grid_best = std::min(grid_best, HuberCost(observations, {x, y}, 1.2, 1.0));
    }
  }
  EXPECT_LE(fix->cost, grid_best + 1e-9);
  EXPECT_GT(fix->cost, 1.0);  // the truth is outside: the bound binds

  // An initial guess outside the bounds is clamped, not followed.
  auto guessed = Multilaterate(ExactRanges(kStoreAps, Eigen::Vector2d(5, 5), 1.2),
                               Eigen::Vector2d(-100.0, 500.0), options);
  ASSERT_TRUE(guessed.has_value());
  EXPECT_NEAR((guessed->position_m - Eigen::Vector2d(5, 5)).norm(), 0.0, 1e-6);
}

TEST(MultilaterationTest, RestartsEscapeALocalMinimumThatOneStartFallsInto) {
  // With these three APs the plain cost has a local minimum near (8.3, -0.3) (cost about 2.9)
  // besides the true fix (8, 6); a single start below the AP1-AP2 line ends there.
  const std::vector<Eigen::Vector3d> aps = {{0, 0, 0}, {20, 0, 0}, {10, 3, 0}};
  const Eigen::Vector2d truth(8.0, 6.0);
  const auto observations = ExactRanges(aps, truth, 0.0);
  MultilaterationOptions options = Options(RobustLoss::kNone, 0.0);
  options.multi_start = false;
  auto single = Multilaterate(observations, Eigen::Vector2d(8.0, -6.0), options);
  ASSERT_TRUE(single.has_value());
  EXPECT_GT((single->position_m - truth).norm(), 5.0);
  EXPECT_GT(single->cost, 1.0);

  options.multi_start = true;
  auto fix = Multilaterate(observations, Eigen::Vector2d(8.0, -6.0), options);
  ASSERT_TRUE(fix.has_value());
  EXPECT_NEAR((fix->position_m - truth).norm(), 0.0, 1e-6);
  EXPECT_LT(fix->cost, 1e-12);
}

TEST(MultilaterationTest, CovarianceScalesWithNoiseAndFollowsTheGeometry) {
  // A long thin layout: x is pinned by the APs at both ends, y less so.
  const std::vector<Eigen::Vector3d> aps = {{0, 0, 0}, {50, 0, 0}, {0, 4, 0}, {50, 4, 0}};
  const Eigen::Vector2d truth(25.0, 2.0);
  auto observations = ExactRanges(aps, truth, 0.0, 1.0);
  const double bumps[] = {0.3, -0.2, -0.25, 0.35};
  for (size_t i = 0; i < observations.size(); ++i) observations[i].range_m += bumps[i];
  auto fix = Multilaterate(observations, std::nullopt, Options(RobustLoss::kNone, 0.0));
  ASSERT_TRUE(fix.has_value());
  const Eigen::Matrix2d c = fix->covariance_m2;
  EXPECT_GT(c(0, 0), 0.0);
  EXPECT_GT(c(1, 1), c(0, 0));  // y is the weak direction here
  EXPECT_NEAR(c(0, 1), c(1, 0), 1e-12);

  auto doubled = observations;
  for (size_t i = 0; i < doubled.size(); ++i) doubled[i].range_m += bumps[i];
  auto fix2 = Multilaterate(doubled, std::nullopt, Options(RobustLoss::kNone, 0.0));
  ASSERT_TRUE(fix2.has_value());
  EXPECT_GT(fix2->covariance_m2.trace(), 2.0 * c.trace());

  // Noiseless data: the residual variance, hence the covariance, is zero.
  auto exact =
      Multilaterate(ExactRanges(aps, truth, 0.0), std::nullopt, Options(RobustLoss::kNone, 0.0));
  ASSERT_TRUE(exact.has_value());
  EXPECT_LT(exact->covariance_m2.norm(), 1e-12);
}

TEST(MultilaterationTest, FewerThanThreeRangesIsAnError) {
  auto observations = ExactRanges({{0, 0, 0}, {10, 0, 0}}, Eigen::Vector2d(3, 4), 0.0);
  auto fix = Multilaterate(observations, std::nullopt, Options(RobustLoss::kHuber, 0.0));
  ASSERT_FALSE(fix.has_value());
  EXPECT_EQ(fix.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(fix.error().message.find("at least 3"), std::string::npos);
  EXPECT_FALSE(Multilaterate({}, std::nullopt, Options(RobustLoss::kHuber)).has_value());
}

TEST(MultilaterationTest, CollinearOrCoincidentApsAreAnError) {
  auto collinear =
      ExactRanges({{0, 0, 3}, {10, 0, 3}, {25, 0, 3}, {40, 0, 3}}, Eigen::Vector2d(12, 5), 1.2);
  auto fix = Multilaterate(collinear, std::nullopt, Options(RobustLoss::kHuber));
  ASSERT_FALSE(fix.has_value());
  EXPECT_EQ(fix.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(fix.error().message.find("collinear"), std::string::npos);

  // Two bands of two APs: four ranges but only two positions.
  auto two_aps =
      ExactRanges({{0, 0, 3}, {0, 0, 3}, {10, 10, 3}, {10, 10, 3}}, Eigen::Vector2d(2, 7), 1.2);
  EXPECT_FALSE(Multilaterate(two_aps, std::nullopt, Options(RobustLoss::kHuber)).has_value());

  auto one_place = ExactRanges({{5, 5, 3}, {5, 5, 6}, {5, 5, 9}}, Eigen::Vector2d(2, 7), 1.2);
  auto coincident = Multilaterate(one_place, std::nullopt, Options(RobustLoss::kHuber));
  ASSERT_FALSE(coincident.has_value());
  EXPECT_NE(coincident.error().message.find("one x-y position"), std::string::npos);
}

TEST(MultilaterationTest, NonFiniteOrBadInputIsRejected) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const auto good = ExactRanges(kStoreAps, Eigen::Vector2d(10, 10), 1.2);
  const auto options = Options(RobustLoss::kHuber);
  ASSERT_TRUE(Multilaterate(good, std::nullopt, options).has_value());

  auto bad = good;
  bad[2].range_m = nan;
  auto fix = Multilaterate(bad, std::nullopt, options);
  ASSERT_FALSE(fix.has_value());
  EXPECT_NE(fix.error().message.find("observation 2"), std::string::npos);
  bad = good;
  bad[0].range_m = inf;
  EXPECT_FALSE(Multilaterate(bad, std::nullopt, options).has_value());
  bad = good;
  bad[1].ap_position_m.z() = nan;
  EXPECT_FALSE(Multilaterate(bad, std::nullopt, options).has_value());
  bad = good;
  bad[3].sigma_m = 0.0;
  EXPECT_FALSE(Multilaterate(bad, std::nullopt, options).has_value());
  bad = good;
  bad[3].sigma_m = -1.0;
  EXPECT_FALSE(Multilaterate(bad, std::nullopt, options).has_value());
  EXPECT_FALSE(Multilaterate(good, Eigen::Vector2d(nan, 1.0), options).has_value());

  MultilaterationOptions bad_options = options;
  bad_options.loss_scale = 0.0;
  EXPECT_FALSE(Multilaterate(good, std::nullopt, bad_options).has_value());
  bad_options = options;
  bad_options.device_z_m = nan;
  EXPECT_FALSE(Multilaterate(good, std::nullopt, bad_options).has_value());
  bad_options = options;
  bad_options.bounds_min = Eigen::Vector2d(10, 0);
  bad_options.bounds_max = Eigen::Vector2d(5, 20);
  EXPECT_FALSE(bad_options.Validate().has_value());
  bad_options = options;
  bad_options.bounds_max.x() = nan;
  EXPECT_FALSE(bad_options.Validate().has_value());
  bad_options = options;
  bad_options.max_iterations = 0;
  EXPECT_FALSE(bad_options.Validate().has_value());
  EXPECT_TRUE(options.Validate().has_value());
}

TEST(MultilaterationTest, OptionsForSiteTakeTheBoundsAndTheAbsoluteDeviceHeight) {
  Site site;
  site.floors = {{0, 0.0, "Ground"}, {1, 4.5, "Upper"}};
  site.bounds_min = Eigen::Vector2d(-1, 2);
  site.bounds_max = Eigen::Vector2d(80, 100);
  const MultilaterationOptions options = OptionsForSite(site, 1, 1.2, RobustLoss::kSoftL1);
  EXPECT_EQ(options.bounds_min, site.bounds_min);
  EXPECT_EQ(options.bounds_max, site.bounds_max);
  EXPECT_DOUBLE_EQ(options.device_z_m, 5.7);
  EXPECT_EQ(options.loss, RobustLoss::kSoftL1);
}

TEST(MultilaterationTest, LossNamesRoundTrip) {
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kSoftL1}) {
    auto parsed = ParseRobustLoss(RobustLossName(loss));
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(*parsed, loss);
  }
  EXPECT_FALSE(ParseRobustLoss("cauchy").has_value());
}

// The Laboratory venue of data/rtt-walks: AP positions, then per epoch the ranged APs' RTT
// distances and the ground truth (SOURCE.md there describes the columns).
// Two-sided ranges here run long by a device offset: SOURCE.md gives a median excess of about
// +1.6 m. "Corrected" least squares subtracts it, as the pipeline subtracts a site's offsets.
constexpr double kOffsetM = 1.6;

struct WalkEpoch {
  std::vector<RangeObservation> observations;
  Eigen::Vector2d truth_m;
};

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  return fields;
}

std::vector<WalkEpoch> LoadLaboratoryWalk(const std::string& walk_file) {
  const std::string dir = std::string(RTTLOC_DATA_DIR) + "/rtt-walks/Laboratory/";
  std::map<int, Eigen::Vector2d> aps;
  std::ifstream ap_file(dir + "AP_idx_Laboratory.csv");
  std::string line;
  std::getline(ap_file, line);  // header (with a byte-order mark)
  while (std::getline(ap_file, line)) {
    const auto f = SplitCsv(line);
    if (f.size() == 3) aps[std::stoi(f[0].substr(2))] = {std::stod(f[1]), std::stod(f[2])};
  }
  std::ifstream walk(dir + walk_file);
  std::getline(walk, line);
  const auto header = SplitCsv(line);
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < header.size(); ++i) column[header[i]] = i;
  std::vector<WalkEpoch> epochs;
  while (std::getline(walk, line)) {
    const auto f = SplitCsv(line);
    if (f.size() != header.size()) continue;
    WalkEpoch epoch;
    epoch.truth_m = {std::stod(f[column.at("M1 Ground Truth_x")]),
                     std::stod(f[column.at("M1 Ground Truth_y")])};
    for (const auto& [k, position] : aps) {
      const std::string prefix = "AP" + std::to_string(k);
      const double range_m = std::stod(f[column.at(prefix + " RTT Distance (m)")]);
      if (range_m == 0.0) continue;  // not ranged in this epoch
      epoch.observations.push_back(
          {Eigen::Vector3d(position.x(), position.y(), 0.0), range_m - kOffsetM, 1.0});
    }
    epochs.push_back(std::move(epoch));
  }
  return epochs;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

TEST(MultilaterationRealDataTest, LaboratoryWalkFixesAreFarBetterThanTheApCentroid) {
  const auto epochs = LoadLaboratoryWalk("1/113.csv");
  ASSERT_GT(epochs.size(), 1000u);
  std::vector<double> plain_m, robust_m, centroid_m;
  MultilaterationOptions options;
  options.device_z_m = 0.0;  // the venue's frame is 2-D
  // Every third epoch (about 0.8 s apart) keeps the test quick under the sanitizers.
  for (size_t e = 0; e < epochs.size(); e += 3) {
    const WalkEpoch& epoch = epochs[e];
    if (epoch.observations.size() < 3) continue;
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (const auto& o : epoch.observations) centroid += o.ap_position_m.head<2>();
    centroid /= static_cast<double>(epoch.observations.size());
    options.loss = RobustLoss::kNone;
    auto plain = Multilaterate(epoch.observations, std::nullopt, options);
    options.loss = RobustLoss::kHuber;
    auto robust = Multilaterate(epoch.observations, std::nullopt, options);
    ASSERT_TRUE(plain.has_value()) << plain.error().ToString();
    ASSERT_TRUE(robust.has_value()) << robust.error().ToString();
    plain_m.push_back((plain->position_m - epoch.truth_m).norm());
    robust_m.push_back((robust->position_m - epoch.truth_m).norm());
    centroid_m.push_back((centroid - epoch.truth_m).norm());
  }
  ASSERT_GT(robust_m.size(), 400u);
  // Measured on these epochs: centroid 5.9 m, plain 2.2 m, Huber 1.8 m median error.
  EXPECT_LT(Median(robust_m), 2.5);
  EXPECT_LT(Median(robust_m), 0.5 * Median(centroid_m));
  EXPECT_LT(Median(robust_m), Median(plain_m));  // the long-range tail is what Huber discounts
}

}  // namespace
}  // namespace rttloc::core
