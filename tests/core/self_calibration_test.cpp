#include "core/self_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::MakeAp;

// A 60 x 40 m floor with eight APs of one vendor at 4 m and one of another (a 450 m AP).
Site StoreSite() {
  Site site = testing::OpenSite(60, 40);
  const char* bssids[] = {"a0:00:00:00:00:01", "a0:00:00:00:00:02", "a0:00:00:00:00:03",
                          "a0:00:00:00:00:04", "a0:00:00:00:00:05", "a0:00:00:00:00:06",
                          "a0:00:00:00:00:07", "a0:00:00:00:00:08"};
  for (int i = 0; i < 8; ++i) {
    site.aps.push_back(MakeAp("ap" + std::to_string(i), 5.0 + 15.0 * (i % 4), 8.0 + 24.0 * (i / 4),
                              4.0, {bssids[i]}));
  }
  site.aps.push_back(MakeAp("odd", 30.0, 20.0, 4.0, {"d0:00:00:00:00:01"}));
  return site;
}

const OffsetKey kMain{*ParseOui("a0:00:00"), SubBand::k5gLow, RangingMode::kOneSided};
const OffsetKey kOdd{*ParseOui("d0:00:00"), SubBand::k5gLow, RangingMode::kOneSided};
const OffsetKey kLate{*ParseOui("a0:00:00"), SubBand::k2g4, RangingMode::kOneSided};

// An offset learned along a walk before a restart: `n` samples from as many places as count.
LearnedOffset Walked(const OffsetKey& key, double offset_m, size_t n, double sd_m) {
  LearnedOffset offset{key, offset_m, n, OffsetSource::kLearned, false, sd_m};
  offset.places = kMostOffsetPlaces;
  return offset;
}

class SelfCalibrationTest : public ::testing::Test {
 protected:
  SelfCalibrationTest()
      : site_(StoreSite()),
        map_(*GridMap::Build(site_, GridOptions{})),
        one_sided_(OneSidedModelParams{}),
        two_sided_(TwoSidedModelParams{}) {}

  // A range to AP `ap` from `device`: offset plus the model's mean plus Gaussian noise of the
  // model's sd (or, with probability `wild`, anything in 0..200 m).
  double Range(int ap, const Eigen::Vector2d& device, double offset_m, double wild = 0.0) {
    const Eigen::Vector3d a = site_.aps[ap].position;
    const double d = (Eigen::Vector3d(device.x(), device.y(), 1.2) - a).norm();
    if (std::uniform_real_distribution<>(0, 1)(random_) < wild) {
      return offset_m + std::uniform_real_distribution<>(0, 200)(random_);
    }
    const OneSidedModelParams paper;
    return offset_m + OneSidedMean(paper, d) +
           std::normal_distribution<>(0, OneSidedSigma(paper, d))(random_);
  }
  Eigen::Vector2d AnywhereOnTheFloor() {
    return {std::uniform_real_distribution<>(0, 60)(random_),
            std::uniform_real_distribution<>(0, 40)(random_)};
  }
  // Feeds `epochs` epochs of one range to each of the eight main APs; with `fixes`, the prior fix
  // is the truth (a perfect filter), else there is none.
  void Feed(SelfCalibrator& calibrator, int epochs, double offset_m, bool fixes, double wild = 0.0,
            int first = 0) {
    for (int e = first; e < first + epochs; ++e) {
      const Eigen::Vector2d device = AnywhereOnTheFloor();
      std::vector<ObservedRange> ranges;
      for (int ap = 0; ap < 8; ++ap)
        ranges.push_back({kMain, ap, Range(ap, device, offset_m, wild)});
      std::optional<PriorFix> prior;
      if (fixes) prior = PriorFix{0.25 * e, device, 1.2, 1.0};
      calibrator.Observe(0.25 * e, ranges, prior);
    }
  }

  // Epoch `e` of a walk in one corner of the floor that hears only the main APs within 30 m,
  // without any fix: a range of kMain from each, and with `late_m`, one of kLate too.
  void FeedCorner(SelfCalibrator& calibrator, int e, double offset_m,
                  std::optional<double> late_m = std::nullopt) {
    const Eigen::Vector2d device(std::uniform_real_distribution<>(2, 14)(random_),
                                 std::uniform_real_distribution<>(2, 10)(random_));
    std::vector<ObservedRange> ranges;
    for (int ap = 0; ap < 8; ++ap) {
      const double distance_m = (site_.aps[ap].position.head<2>() - device).norm();
      if (distance_m >= 30.0) continue;
      ranges.push_back({kMain, ap, Range(ap, device, offset_m)});
      if (late_m) ranges.push_back({kLate, ap, Range(ap, device, *late_m)});
    }
    calibrator.Observe(0.25 * e, ranges, std::nullopt);
  }

  // Feeds `epochs` epochs of one range of kOdd from a device that stands at `device` (the fix is
  // the truth): the model's mean, the place's own excess `excess_m`, and 1 m of noise.
  void FeedStill(SelfCalibrator& calibrator, int epochs, const Eigen::Vector2d& device,
                 double offset_m, double excess_m, int first = 0) {
    const double d = (Eigen::Vector3d(device.x(), device.y(), 1.2) - site_.aps[8].position).norm();
    for (int e = first; e < first + epochs; ++e) {
      const double range_m = offset_m + OneSidedMean(OneSidedModelParams{}, d) + excess_m +
                             std::normal_distribution<>(0, 1.0)(random_);
      calibrator.Observe(0.25 * e, {{kOdd, 8, range_m}}, PriorFix{0.25 * e, device, 1.2, 1.0});
    }
  }
  // Epochs `first`.. of ranges to the eight main APs from a device that stands at `device`, the
  // fix the truth, with the model's noise.
  void FeedMainStill(SelfCalibrator& calibrator, int first, int epochs,
                     const Eigen::Vector2d& device, double offset_m) {
    for (int e = first; e < first + epochs; ++e) {
      std::vector<ObservedRange> ranges;
      for (int ap = 0; ap < 8; ++ap) ranges.push_back({kMain, ap, Range(ap, device, offset_m)});
      calibrator.Observe(0.25 * e, ranges, PriorFix{0.25 * e, device, 1.2, 1.0});
    }
  }
  // The same, walking anywhere on the floor, with the model's noise.
  void FeedOddWalking(SelfCalibrator& calibrator, int epochs, double offset_m, int first) {
    for (int e = first; e < first + epochs; ++e) {
      const Eigen::Vector2d device = AnywhereOnTheFloor();
      calibrator.Observe(0.25 * e, {{kOdd, 8, Range(8, device, offset_m)}},
                         PriorFix{0.25 * e, device, 1.2, 1.0});
    }
  }

  Site site_;
  GridMap map_;
  OneSidedModel one_sided_;
  TwoSidedRatioModel two_sided_;
  std::mt19937 random_{11};
};

TEST_F(SelfCalibrationTest, AOneSidedKeyWaitsThenInitialisesWithoutAnyPosition) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  Feed(calibrator, 7, 2612.0, /*fixes=*/false);  // 56 ranges: not enough yet
  EXPECT_FALSE(calibrator.Offset(kMain).has_value());
  Feed(calibrator, 1, 2612.0, false, 0.0, 7);
  const auto offset = calibrator.Offset(kMain);
  ASSERT_TRUE(offset.has_value());
  EXPECT_NEAR(offset->offset_m, 2612.0, 10.0);
  EXPECT_DOUBLE_EQ(offset->sd_m, SelfCalibrationOptions{}.floor_init_sd_m);
  const auto learned = calibrator.Offsets();
  ASSERT_EQ(learned.size(), 1u);
  EXPECT_EQ(learned[0].source, OffsetSource::kInitialised);
  EXPECT_FALSE(learned[0].mismatch);
}

// Without positions the device could be anywhere on the floor, but a walk keeps to part of it and
// hears only the APs near it. Taking each range with a place of its own puts the offset far off;
// with each epoch's ranges from one place, near the truth.
TEST_F(SelfCalibrationTest, AWalkInOneCornerStartsNearTheTruthFromWholeEpochs) {
  SelfCalibrationOptions alone;
  alone.joint_epochs = 0;
  for (int seed = 1; seed <= 6; ++seed) {
    double error_m[2];
    for (const bool joint : {true, false}) {
      random_.seed(seed);
      SelfCalibrator calibrator(site_, map_, joint ? SelfCalibrationOptions{} : alone, one_sided_,
                                two_sided_);
      for (int e = 0; e < 40; ++e) FeedCorner(calibrator, e, 2612.0);
      const auto offset = calibrator.Offset(kMain);
      ASSERT_TRUE(offset.has_value());
      error_m[joint] = std::fabs(offset->offset_m - 2612.0);
    }
    // Measured: within 1.8 m jointly, 3.2-7.8 m off alone.
    EXPECT_LT(error_m[true], 2.5) << "seed " << seed;
    EXPECT_LT(error_m[true], error_m[false]) << "seed " << seed;
  }
}

// The same APs and walk in a corner of floors so large that the floor mixture is far off (137 m
// on the 220 m floor, measured alone): the first round searches as far as the floor's farthest
// distance, so the first joint start is already near the truth (a search within 60 m started
// 90-92 m off on these seeds at 220 m, and 173-197 m at 320 m). Both floors' 4 m lattices would
// have more than 2000 places, so their lattices are coarser.
TEST_F(SelfCalibrationTest, AVeryLargeFloorStartsNearTheTruthAtOnce) {
  const std::vector<SiteAp> aps = site_.aps;
  for (const int side_m : {220, 320}) {
    site_ = testing::OpenSite(side_m, side_m);
    site_.aps = aps;
    map_ = *GridMap::Build(site_, GridOptions{});
    for (int seed = 1; seed <= 2; ++seed) {
      random_.seed(seed);
      SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
      int e = 0;
      while (!calibrator.Offset(kMain) && e < 40) FeedCorner(calibrator, e++, 2612.0);
      ASSERT_TRUE(calibrator.Offset(kMain).has_value()) << side_m << " m, seed " << seed;
      // Measured within 2.1 m at the first start before the still start, and with it 1.51 m at most
      // but on the 220 m floor's seed 2 (0.3 m before, 4.0 m now): a device that jumps about a
      // 12 x 8 m corner each epoch is nearer to standing at one place there than to walking.
      EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 4.5)
          << side_m << " m, seed " << seed << ", epoch " << e;
    }
  }
}

// A key first heard after the joint starts' epochs (kMain's started at about epoch 12, so with
// 60 they end at about 72) starts from whole epochs too, against kMain held at its offset, on a
// floor where its mixture alone is far off.
TEST_F(SelfCalibrationTest, AKeyFirstHeardAfterTheJointStartsStartsFromWholeEpochs) {
  const std::vector<SiteAp> aps = site_.aps;
  site_ = testing::OpenSite(120, 120);
  site_.aps = aps;
  map_ = *GridMap::Build(site_, GridOptions{});
  SelfCalibrationOptions options;
  options.joint_epochs = 60;
  for (int seed = 1; seed <= 3; ++seed) {
    random_.seed(seed);
    SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
    int e = 0;
    for (; e < 100; ++e) FeedCorner(calibrator, e, 2612.0);
    ASSERT_TRUE(calibrator.Offset(kMain).has_value());
    const double main_m = calibrator.Offset(kMain)->offset_m;
    while (!calibrator.Offset(kLate) && e < 200) FeedCorner(calibrator, e++, 2612.0, 2520.0);
    ASSERT_TRUE(calibrator.Offset(kLate).has_value()) << "seed " << seed;
    // Measured within 2.8 m (its floor mixture alone: 65-68 m off).
    EXPECT_NEAR(calibrator.Offset(kLate)->offset_m, 2520.0, 4.0) << "seed " << seed;
    EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->offset_m, main_m) << "seed " << seed;
  }
}

// The joint start is made again every 20 epochs for the 240 after the first, then no more.
TEST_F(SelfCalibrationTest, AJointStartIsRepeatedForItsEpochsThenStops) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  std::vector<OffsetChange> changes;
  for (int e = 0; e < 400; ++e) {
    FeedCorner(calibrator, e, 2612.0);
    for (OffsetChange& change : calibrator.TakeChanges()) changes.push_back(change);
  }
  ASSERT_FALSE(changes.empty());
  ASSERT_TRUE(changes.front().first);
  const double first_s = changes.front().t_s;
  size_t repeats = 0;
  for (size_t i = 1; i < changes.size(); ++i) {
    EXPECT_FALSE(changes[i].first);
    // Without fixes nothing is refitted: every later change is a repeat, on the 20-epoch beat.
    const double epochs = (changes[i].t_s - first_s) / 0.25;
    EXPECT_NEAR(std::fmod(epochs + 0.5, 20.0), 0.5, 1e-6) << changes[i].t_s;
    EXPECT_LE(epochs, 240.5);
    ++repeats;
  }
  EXPECT_GT(repeats, 2u);
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 3.0);
}

TEST_F(SelfCalibrationTest, EveryChangeOfAnOffsetIsTakenOnceAndInOrder) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  Feed(calibrator, 8, 2612.0, /*fixes=*/false);  // initialised in the eighth epoch
  std::vector<OffsetChange> changes = calibrator.TakeChanges();
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_TRUE(changes[0].first);
  EXPECT_FALSE(changes[0].from_fixes);
  EXPECT_DOUBLE_EQ(changes[0].t_s, 0.25 * 7);
  EXPECT_EQ(changes[0].offset.source, OffsetSource::kInitialised);
  EXPECT_DOUBLE_EQ(changes[0].offset.offset_m, calibrator.Offset(kMain)->offset_m);
  EXPECT_DOUBLE_EQ(changes[0].prior_m, SelfCalibrationOptions{}.one_sided_prior_m);
  EXPECT_TRUE(calibrator.TakeChanges().empty());

  Feed(calibrator, 10, 2612.0, /*fixes=*/true, 0.0, 8);  // 80 samples: four refits
  changes = calibrator.TakeChanges();
  ASSERT_EQ(changes.size(), 4u);
  for (size_t i = 0; i < changes.size(); ++i) {
    EXPECT_FALSE(changes[i].first);
    EXPECT_EQ(changes[i].offset.source, OffsetSource::kLearned);
    if (i > 0) {
      EXPECT_GT(changes[i].t_s, changes[i - 1].t_s);
    }
  }
  EXPECT_DOUBLE_EQ(changes.back().offset.offset_m, calibrator.Offset(kMain)->offset_m);
  EXPECT_DOUBLE_EQ(changes.back().offset.sd_m, calibrator.Offset(kMain)->sd_m);
}

TEST_F(SelfCalibrationTest, AFirstOffsetIsDescribedWithWhereItCameFrom) {
  OffsetChange change{
      1.0, {kMain, 2612.34, 60, OffsetSource::kInitialised, false, 30.0}, true, false, 2618.34};
  EXPECT_EQ(FirstOffsetMessage(change),
            "the first offset of a0:00:00 5g-low one_sided is 2612.3 m (doubt 30.0 m), from 60 "
            "ranges with the device anywhere on the floor");
  change.offset = {kOdd, 455.0, 64, OffsetSource::kInitialised, true, 10.0};
  change.from_fixes = true;
  EXPECT_EQ(FirstOffsetMessage(change),
            "the first offset of d0:00:00 5g-low one_sided is 455.0 m (doubt 10.0 m), from 64 "
            "ranges against the filter's fixes; 2163.3 m from the prior (2618.3 m): a gross "
            "mismatch (an AP of another make, or a firmware of its own?)");
}

TEST_F(SelfCalibrationTest, AFarFromPriorApIsFoundAndMarkedAsAGrossMismatch) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  // The odd AP alone: too few APs for the floor, so it waits for fixes, then fits to them.
  for (int e = 0; e < 80; ++e) {
    const Eigen::Vector2d device = AnywhereOnTheFloor();
    calibrator.Observe(
        0.25 * e, {{kOdd, 8, Range(8, device, 455.0)}},
        e < 20 ? std::nullopt : std::optional<PriorFix>({0.25 * e, device, 1.2, 1.0}));
  }
  const auto offsets = calibrator.Offsets();
  ASSERT_EQ(offsets.size(), 1u);
  EXPECT_NE(offsets[0].source, OffsetSource::kPrior);
  EXPECT_TRUE(offsets[0].mismatch);  // 2618 m prior, 455 m truth
  EXPECT_NEAR(offsets[0].offset_m, 455.0, 3.0);
}

// An initialisation from fixes searches around the ranges' median excess: a third of wild ranges
// (up to 200 m long) must not pull it away from the maximum-likelihood offset.
TEST_F(SelfCalibrationTest, AnInitialisationFromFixesIgnoresWildRanges) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  Feed(calibrator, 8, 2612.0, /*fixes=*/true, /*wild=*/0.33);  // 64 ranges: initialised
  const auto offsets = calibrator.Offsets();
  ASSERT_EQ(offsets.size(), 1u);
  EXPECT_EQ(offsets[0].source, OffsetSource::kInitialised);
  EXPECT_NEAR(offsets[0].offset_m, 2612.0, 3.0);
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->sd_m, SelfCalibrationOptions{}.fix_init_sd_m);
}

TEST_F(SelfCalibrationTest, LearningWithGoodFixesConvergesInBoundedSteps) {
  SelfCalibrationOptions options;
  SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
  // 18 m off, with no samples behind it (a restored offset's samples count, see below).
  calibrator.Restore({{kMain, 2630.0, 0, OffsetSource::kLearned, false, 5.0}});
  double previous = 2630.0;
  for (int round = 0; round < 40; ++round) {
    Feed(calibrator, 3, 2612.0, /*fixes=*/true, 0.0, 3 * round);
    const double now = calibrator.Offset(kMain)->offset_m;
    EXPECT_LE(std::fabs(now - previous), options.max_step_m + 1e-9);
    previous = now;
  }
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 1.0);
  EXPECT_LT(calibrator.Offset(kMain)->sd_m, 3.0);  // the doubt shrank with the steps
  EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kLearned);
  EXPECT_GE(calibrator.Offsets()[0].n, 900u);
}

// After a restart the offset learned before counts as the samples it was learned from: new
// samples as many as those land it halfway, as they would in a run that never stopped. A restored
// offset with nothing behind it gives way to them.
TEST_F(SelfCalibrationTest, ARestoredOffsetWeighsAsTheSamplesBehindIt) {
  SelfCalibrator weighty(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  weighty.Restore({Walked(kMain, 2616.0, 1000, 0.5)});
  Feed(weighty, 125, 2612.0, /*fixes=*/true);  // 1000 samples
  EXPECT_NEAR(weighty.Offset(kMain)->offset_m, 2614.0, 0.5);

  SelfCalibrator bare(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  bare.Restore({{kMain, 2616.0, 0, OffsetSource::kLearned, false, 0.5}});
  Feed(bare, 125, 2612.0, /*fixes=*/true);
  EXPECT_NEAR(bare.Offset(kMain)->offset_m, 2612.0, 0.5);
}

// The samples behind a restored offset stand in only for what the window would still hold: once
// it is full of new ones, the restored offset is forgotten.
TEST_F(SelfCalibrationTest, ARestoredOffsetIsForgottenOnceTheWindowIsFull) {
  SelfCalibrationOptions options;
  options.window = 400;
  SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
  calibrator.Restore({Walked(kMain, 2616.0, 5000, 0.5)});
  Feed(calibrator, 25, 2612.0, /*fixes=*/true);  // 200 samples: half the window is new
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2614.0, 0.6);
  Feed(calibrator, 75, 2612.0, /*fixes=*/true, 0.0, 25);
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 0.5);
}

// The samples of one place share its excess: an offset learned standing still weighs as one
// place, however many samples stand behind it, and a walk's places outweigh it.
TEST_F(SelfCalibrationTest, ARestoredOffsetLearnedAtOnePlaceGivesWayToAWalk) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  LearnedOffset still{kMain, 2616.0, 5000, OffsetSource::kLearned, false, 0.5};
  still.places = 1;
  calibrator.Restore({still});
  Feed(calibrator, 250, 2612.0, /*fixes=*/true);  // 2000 samples from the floor's 24 cells
  EXPECT_NEAR(static_cast<double>(calibrator.Offsets()[0].places), 24.0, 1.0);
  // As 5000 samples it would hold the offset near 2614.9 m.
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 1.0);
}

// The same within one run: ten minutes standing at one place whose excess looks like a 4 m higher
// offset, then a walk. The stay's samples stay in the window, but its place weighs as one of the
// window's places, so the walk's places outweigh it.
TEST_F(SelfCalibrationTest, AStayWeighsAsOnePlaceOfTheWindow) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  calibrator.Restore({{kMain, 2616.0, 0, OffsetSource::kLearned, false, 0.5}});
  FeedMainStill(calibrator, 0, 625, Eigen::Vector2d(22.0, 13.0), 2616.0);  // 5000 samples
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2616.0, 0.5);
  Feed(calibrator, 250, 2612.0, /*fixes=*/true, 0.0, 625);  // 2000 samples from 24 cells
  // As 5000 samples the stay would hold the offset near 2614.9 m.
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 1.0);
}

// A refit reads the window's likelihood from a table kept up to date sample by sample: after the
// window has slid on many times, and the offset has moved far enough for the table to move with it,
// the offset is still the maximum-likelihood one of the window's samples, found by brute force
// (each epoch is at a place of its own, so no place weighs less than its samples).
TEST_F(SelfCalibrationTest, TheRefitIsTheWindowsMaximumLikelihoodOffset) {
  SelfCalibrationOptions options;
  options.window = 40;
  options.refit_every = 8;  // one refit at the end of every epoch of eight ranges
  SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
  calibrator.Restore({Walked(kMain, 2640.0, 100, 5.0)});  // 28 m off
  std::vector<std::pair<double, double>> fed;             // (range, distance)
  for (int e = 0; e < 150; ++e) {
    const Eigen::Vector2d device = AnywhereOnTheFloor();
    std::vector<ObservedRange> ranges;
    for (int ap = 0; ap < 8; ++ap) {
      ranges.push_back({kMain, ap, Range(ap, device, 2612.0, 0.05)});
      const Eigen::Vector3d at(device.x(), device.y(), 1.2);
      fed.emplace_back(ranges.back().measured_m, (at - site_.aps[ap].position).norm());
    }
    calibrator.Observe(0.25 * e, ranges, PriorFix{0.25 * e, device, 1.2, 1.0});
  }
  auto nll = [&](double offset) {
    double total = 0.0;
    for (size_t i = fed.size() - options.window; i < fed.size(); ++i)
      total -= std::log(one_sided_.Density(fed[i].first - offset, fed[i].second));
    return total;
  };
  double best = 2600.0, best_nll = nll(best);
  for (double o = 2600.0; o <= 2625.0; o += 0.001) {
    if (const double value = nll(o); value < best_nll) best = o, best_nll = value;
  }
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, best, 0.02);
  EXPECT_NEAR(best, 2612.0, 1.5);
}

TEST_F(SelfCalibrationTest, OutliersAndUnconfidentFixesDoNotMoveIt) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  calibrator.Restore({Walked(kMain, 2612.0, 100, 1.0)});
  Feed(calibrator, 150, 2612.0, /*fixes=*/true, /*wild=*/0.2);
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 1.5);
  // Fixes less confident than the threshold teach nothing.
  const double before = calibrator.Offset(kMain)->offset_m;
  for (int e = 0; e < 100; ++e) {
    const Eigen::Vector2d device = AnywhereOnTheFloor();
    std::vector<ObservedRange> ranges;
    for (int ap = 0; ap < 8; ++ap) ranges.push_back({kMain, ap, Range(ap, device, 2700.0)});
    calibrator.Observe(
        100.0 + 0.25 * e, ranges,
        PriorFix{100.0 + 0.25 * e, device, 1.2, SelfCalibrationOptions{}.max_fix_accuracy_m + 1.0});
  }
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->offset_m, before);
}

// Places are counted as the samples weigh: a device that stands still but for its first three
// fixes, a cell away, is at one place (the two cells it touched gave a radius of 8 / sqrt(2) m
// where its offsets could be 8 m off).
TEST_F(SelfCalibrationTest, AFewFixesElsewhereDoNotMakeAStillDeviceAWalker) {
  const SelfCalibrationOptions options;
  SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
  calibrator.Restore({{kMain, 2612.0, 0, OffsetSource::kLearned, false, 5.0}});
  FeedMainStill(calibrator, 0, 3, Eigen::Vector2d(32.0, 13.0), 2612.0);
  FeedMainStill(calibrator, 3, 100, Eigen::Vector2d(22.0, 13.0), 2612.0);
  EXPECT_EQ(calibrator.Offsets()[0].places, 1u);
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->place_doubt_m, options.max_fix_accuracy_m);
  // Half the samples at each: two places.
  FeedMainStill(calibrator, 103, 97, Eigen::Vector2d(32.0, 13.0), 2612.0);
  EXPECT_EQ(calibrator.Offsets()[0].places, 2u);
}

// A NIC that ranges once every 1.25 s: the fix before each epoch is that old, and still the one to
// learn from (a gate of 1 s learned nothing from such a NIC's fixes).
TEST_F(SelfCalibrationTest, ASlowNicLearnsFromItsLastFix) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  calibrator.Restore({Walked(kMain, 2604.0, 100, 1.0)});
  const Eigen::Vector2d device(22.0, 17.0);
  for (int e = 1; e <= 300; ++e) {
    std::vector<ObservedRange> ranges;
    for (int ap = 0; ap < 8; ++ap) ranges.push_back({kMain, ap, Range(ap, device, 2612.0)});
    calibrator.Observe(1.25 * e, ranges, PriorFix{1.25 * (e - 1), device, 1.2, 1.0});
  }
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 1.0);
}

// A fix good enough to learn from may still be 8 m off, and a device that stands still puts that
// error into every offset it learns: such an offset is no surer than the fix, and one learned at
// many places (24 cells of 10 m here) is surer by their square root.
TEST_F(SelfCalibrationTest, AnOffsetLearnedAtFewPlacesIsNoSurerThanItsFixes) {
  const SelfCalibrationOptions options;
  SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
  calibrator.Restore({{kMain, 2612.0, 0, OffsetSource::kLearned, false, 5.0}});
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->place_doubt_m, 0.0);  // not learned from fixes yet
  const Eigen::Vector2d still(22.0, 13.0);
  FeedMainStill(calibrator, 0, 100, still, 2612.0);
  EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kLearned);
  EXPECT_EQ(calibrator.Offsets()[0].places, 1u);
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->place_doubt_m, options.max_fix_accuracy_m);
  EXPECT_LT(calibrator.Offset(kMain)->sd_m, 1.0);  // what the steps say: too sure

  // The walk's 24 cells hold about as many samples each, and the still place weighs as one of
  // them: about 24 places.
  Feed(calibrator, 400, 2612.0, /*fixes=*/true, 0.0, 100);
  const size_t places = calibrator.Offsets()[0].places;
  EXPECT_NEAR(static_cast<double>(places), 24.0, 1.0);
  EXPECT_NEAR(calibrator.Offset(kMain)->place_doubt_m,
              options.max_fix_accuracy_m / std::sqrt(static_cast<double>(places)), 1e-12);

  // Two-sided fixes are a metre or so off, not the gate's 8 m.
  const OffsetKey two{*ParseOui("a0:00:00"), SubBand::k5gLow, RangingMode::kTwoSided};
  for (int e = 0; e < 100; ++e) {
    calibrator.Observe(25.0 + 0.25 * e,
                       {{two, 0, 1.07 * (site_.aps[0].position.head<2>() - still).norm()}},
                       PriorFix{25.0 + 0.25 * e, still, 1.2, 1.0});
  }
  EXPECT_DOUBLE_EQ(calibrator.Offset(two)->place_doubt_m, 0.0);
}

// A restored offset's places count for as long as the samples behind it do.
TEST_F(SelfCalibrationTest, ARestoredOffsetKeepsItsPlacesWhileItsSamplesCount) {
  SelfCalibrationOptions options;
  options.window = 400;
  SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
  LearnedOffset walked{kMain, 2612.0, 5000, OffsetSource::kLearned, false, 0.5};
  walked.places = 25;
  calibrator.Restore({walked});
  const Eigen::Vector2d still(22.0, 13.0);
  FeedMainStill(calibrator, 0, 25, still, 2612.0);  // 200 samples: half the window
  EXPECT_EQ(calibrator.Offsets()[0].places, 25u);
  EXPECT_NEAR(calibrator.Offset(kMain)->place_doubt_m, options.max_fix_accuracy_m / 5.0, 1e-12);
  FeedMainStill(calibrator, 25, 50, still, 2612.0);  // the window: new samples, one place
  EXPECT_EQ(calibrator.Offsets()[0].places, 1u);
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->place_doubt_m, options.max_fix_accuracy_m);
}

TEST_F(SelfCalibrationTest, SiteOffsetsStayAndTwoSidedKeysStartAtZero) {
  site_.offsets.push_back({kMain, 2600.0});
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  Feed(calibrator, 200, 2612.0, /*fixes=*/true);
  EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());  // 12 m: within a fresh start's doubt
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->offset_m, 2600.0);
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->sd_m, 0.0);
  EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kSite);
  const OffsetKey two{*ParseOui("a0:00:00"), SubBand::k5gLow, RangingMode::kTwoSided};
  ASSERT_TRUE(calibrator.Offset(two).has_value());
  EXPECT_DOUBLE_EQ(calibrator.Offset(two)->offset_m, 0.0);
  EXPECT_DOUBLE_EQ(calibrator.Offset(two)->sd_m, 1.0);
}

TEST_F(SelfCalibrationTest, RestoredOffsetsAreUsedAtOnceAndPriorsAreNotRestored) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  calibrator.Restore(
      {Walked(kMain, 2611.0, 5000, 0.7), {kOdd, 2618.0, 0, OffsetSource::kPrior, false, 0.0}});
  ASSERT_TRUE(calibrator.Offset(kMain).has_value());
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->offset_m, 2611.0);
  EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kRestored);
  EXPECT_FALSE(calibrator.Offset(kOdd).has_value());
}

// A restored offset that is grossly wrong (the NIC changed, or the AP's firmware) is found on its
// first ranges, with fixes or without, and learned again from them; the samples it stood for are
// forgotten, so it does not linger halfway.
TEST_F(SelfCalibrationTest, AStaleRestoredOffsetIsFoundAndLearnedAgain) {
  for (const bool fixes : {true, false}) {
    SCOPED_TRACE(fixes ? "with fixes" : "without fixes");
    SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
    calibrator.Restore({Walked(kMain, 2762.0, 5000, 0.5)});
    Feed(calibrator, 7, 2612.0, fixes);  // 56 ranges: not checked yet
    EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());
    Feed(calibrator, 1, 2612.0, fixes, 0.0, 7);
    const std::vector<StaleOffset> stale = calibrator.TakeStaleOffsets();
    ASSERT_EQ(stale.size(), 1u);
    EXPECT_EQ(stale[0].key, kMain);
    EXPECT_NEAR(stale[0].offset_m, 2762.0, 0.5);  // its refits moved it a little
    EXPECT_NEAR(stale[0].estimate_m, 2612.0, 10.0);
    EXPECT_FALSE(stale[0].from_site);
    EXPECT_FALSE(stale[0].kept);
    EXPECT_EQ(stale[0].ranges, SelfCalibrationOptions{}.init_samples);
    EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());  // taken once
    EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kInitialised);
    EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->offset_m, stale[0].estimate_m);
    Feed(calibrator, 250, 2612.0, /*fixes=*/true, 0.0, 8);
    EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 1.0);
    EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());  // checked once per restore
  }
}

// A check without fixes has the floor's 30 m of doubt, so it lets 25 m pass; the check from fixes
// that follows has 10 m and does not.
TEST_F(SelfCalibrationTest, ACheckFromTheFloorIsFollowedByOneFromFixes) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  calibrator.Restore({Walked(kMain, 2637.0, 5000, 0.5)});
  Feed(calibrator, 16, 2612.0, /*fixes=*/false);  // two floor checks' worth
  EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());
  EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->offset_m, 2637.0);
  Feed(calibrator, 8, 2612.0, /*fixes=*/true, 0.0, 16);
  const std::vector<StaleOffset> stale = calibrator.TakeStaleOffsets();
  ASSERT_EQ(stale.size(), 1u);
  EXPECT_NEAR(stale[0].estimate_m, 2612.0, 3.0);
  EXPECT_EQ(StaleOffsetMessage({kMain, 2637.0, 2612.04, 64}),
            "the restored offset of a0:00:00 5g-low one_sided (2637.0 m) is 25.0 m from what its "
            "first 64 ranges say (2612.0 m): learning it again from there");
  EXPECT_EQ(StaleOffsetMessage({kMain, 2637.0, 2612.04, 64, true, true}),
            "the site's offset of a0:00:00 5g-low one_sided (2637.0 m) is 25.0 m from what its "
            "first 64 ranges say (2612.0 m): kept, since [Calibration] RefineSiteOffsets=no: is "
            "the site file's offset out of date?");
}

// A device that stands still hears the one AP of a small vendor from one place, whose own excess
// (25 m here) no fix can tell from the offset: such a check is no closer than the floor's (60 m),
// so the true offset stands and a 150 m one is still found. A check from several places follows
// and finds 25 m.
TEST_F(SelfCalibrationTest, OneApHeardFromOnePlaceChecksAnOffsetNoCloserThanTheFloor) {
  const Eigen::Vector2d kiosk(10.0, 10.0);
  {
    SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
    calibrator.Restore({Walked(kOdd, 455.0, 5000, 0.5)});
    FeedStill(calibrator, 200, kiosk, 455.0, 25.0);
    EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());
    EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kLearned);  // refined, not restarted
  }
  {
    SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
    calibrator.Restore({Walked(kOdd, 605.0, 5000, 0.5)});
    FeedStill(calibrator, 60, kiosk, 455.0, 0.0);
    const std::vector<StaleOffset> stale = calibrator.TakeStaleOffsets();
    ASSERT_EQ(stale.size(), 1u);
    EXPECT_NEAR(stale[0].estimate_m, 455.0, 10.0);
  }
  {
    SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
    calibrator.Restore({Walked(kOdd, 480.0, 5000, 0.5)});
    FeedStill(calibrator, 120, kiosk, 455.0, 0.0);
    EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());
    FeedOddWalking(calibrator, 60, 455.0, 120);
    const std::vector<StaleOffset> stale = calibrator.TakeStaleOffsets();
    ASSERT_EQ(stale.size(), 1u);
    EXPECT_NEAR(stale[0].estimate_m, 455.0, 10.0);
  }
}

// A site offset is a survey's: one its first ranges contradict is reported, and replaced only when
// the site's offsets are refined.
TEST_F(SelfCalibrationTest, AStaleSiteOffsetIsReportedAndReplacedOnlyWhenRefined) {
  site_.offsets.push_back({kMain, 2762.0});
  for (const bool refine : {false, true}) {
    SCOPED_TRACE(refine ? "refined" : "kept");
    SelfCalibrationOptions options;
    options.refine_site_offsets = refine;
    SelfCalibrator calibrator(site_, map_, options, one_sided_, two_sided_);
    Feed(calibrator, 8, 2612.0, /*fixes=*/true);
    const std::vector<StaleOffset> stale = calibrator.TakeStaleOffsets();
    ASSERT_EQ(stale.size(), 1u);
    EXPECT_TRUE(stale[0].from_site);
    EXPECT_EQ(stale[0].kept, !refine);
    EXPECT_NEAR(stale[0].estimate_m, 2612.0, 10.0);
    Feed(calibrator, 100, 2612.0, /*fixes=*/true, 0.0, 8);
    EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());
    if (refine) {
      EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2612.0, 1.0);
      EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kLearned);
    } else {
      EXPECT_DOUBLE_EQ(calibrator.Offset(kMain)->offset_m, 2762.0);
      EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kSite);
    }
  }
}

TEST_F(SelfCalibrationTest, ARestoredOffsetTheRangesBearOutIsKept) {
  SelfCalibrator calibrator(site_, map_, SelfCalibrationOptions{}, one_sided_, two_sided_);
  calibrator.Restore({Walked(kMain, 2620.0, 1000, 0.5)});  // 8 m off
  Feed(calibrator, 125, 2612.0, /*fixes=*/true);
  EXPECT_TRUE(calibrator.TakeStaleOffsets().empty());
  EXPECT_NEAR(calibrator.Offset(kMain)->offset_m, 2616.0, 0.6);  // half its samples' weight
  EXPECT_EQ(calibrator.Offsets()[0].source, OffsetSource::kLearned);
}

TEST(SelfCalibrationOptionsTest, ValidateRejectsNonsense) {
  SelfCalibrationOptions options;
  EXPECT_TRUE(options.Validate().has_value());
  options.window = 3;
  EXPECT_FALSE(options.Validate().has_value());
  options = {};
  options.max_step_m = 0.0;
  EXPECT_FALSE(options.Validate().has_value());
  EXPECT_EQ(*ParseOffsetSource("learned"), OffsetSource::kLearned);
  EXPECT_FALSE(ParseOffsetSource("guessed").has_value());
}

}  // namespace
}  // namespace rttloc::core
