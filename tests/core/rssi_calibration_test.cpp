#include "core/rssi_calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/sim/rng.h"
#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::MakeAp;

// A 60 x 40 m floor with twelve APs at 4 m.
Site TwelveAps() {
  Site site = testing::OpenSite(60, 40);
  for (int i = 0; i < 12; ++i) {
    char bssid[32];
    std::snprintf(bssid, sizeof bssid, "a0:00:00:00:00:%02x", i + 1);
    site.aps.push_back(
        MakeAp("ap" + std::to_string(i), 5.0 + 16.5 * (i % 4), 5.0 + 15.0 * (i / 4), 4.0, {bssid}));
  }
  return site;
}

// True P0s: the APs transmit 20 dBm or so, well above the prior's 0 dBm, and differ by AP.
double TrueP0(int ap) { return -28.0 + 1.5 * ((ap * 7) % 5) - 3.0; }

class RssiCalibrationTest : public ::testing::Test {
 protected:
  RssiCalibrationTest()
      : site_(TwelveAps()), map_(*GridMap::Build(site_, GridOptions{})), model_(params_) {}

  Eigen::Vector3d ApPosition(int ap) const { return site_.aps[ap].position; }

  // One scan's levels from `device` (z 1.2 m), with the model's own n and a shadowing sd of
  // `sd_db`; with probability `wild` a level is anything in -100..-20 dBm. Levels below -92 dBm
  // are not heard.
  std::vector<RssiLevel> Scan(const Eigen::Vector2d& device, Rng& rng, double sd_db = 6.0,
                              double wild = 0.0) const {
    std::vector<RssiLevel> levels;
    for (int ap = 0; ap < static_cast<int>(site_.aps.size()); ++ap) {
      const double d = (ApPosition(ap) - Eigen::Vector3d(device.x(), device.y(), 1.2)).norm();
      double level = RssiMeanDbm(TrueP0(ap), params_.exponent, d) + rng.Normal(0.0, sd_db);
      if (rng.Uniform() < wild) level = rng.Uniform(-100.0, -20.0);
      if (level < -92.0) continue;
      levels.push_back({ap, BandFamily::k5g, level});
    }
    return levels;
  }

  Eigen::Vector2d RandomPoint(Rng& rng) const {
    return {rng.Uniform(0.5, 59.5), rng.Uniform(0.5, 39.5)};
  }

  static PriorFix FixAt(const Eigen::Vector2d& p, double t_s, double accuracy_m = 1.0) {
    return PriorFix{t_s, p, 1.2, accuracy_m};
  }

  double MeanTrueP0() const {
    double sum = 0.0;
    for (int ap = 0; ap < 12; ++ap) sum += TrueP0(ap);
    return sum / 12.0;
  }

  RssiModelParams params_;
  Site site_;
  GridMap map_;
  RssiModel model_;
};

TEST_F(RssiCalibrationTest, NothingIsUsedUntilTheBandIsInitialised) {
  RssiCalibrator calibrator(site_, map_, model_, RssiCalibrationOptions{});
  EXPECT_FALSE(calibrator.P0(0, BandFamily::k5g).has_value());
  RssiCalibrationOptions off;
  off.enabled = false;
  RssiCalibrator prior(site_, map_, model_, off);
  ASSERT_TRUE(prior.P0(0, BandFamily::k5g).has_value());
  EXPECT_DOUBLE_EQ(prior.P0(0, BandFamily::k5g)->p0_dbm, -46.7);
  EXPECT_DOUBLE_EQ(prior.P0(0, BandFamily::k5g)->sd_db, 10.0);
}

TEST_F(RssiCalibrationTest, FromFixesEachApConvergesFromABadStartInBoundedSteps) {
  RssiCalibrationOptions options;
  RssiCalibrator calibrator(site_, map_, model_, options);
  Rng rng(7);
  double t = 0.0;
  std::optional<double> previous;
  double largest_step = 0.0;
  for (int scan = 0; scan < 600; ++scan, t += 3.0) {
    const Eigen::Vector2d p = RandomPoint(rng);
    calibrator.Observe(t, Scan(p, rng), FixAt(p, t - 0.25));
    if (auto now = calibrator.P0(3, BandFamily::k5g)) {
      if (previous && scan > 20)
        largest_step = std::max(largest_step, std::fabs(*previous - now->p0_dbm));
      previous = now->p0_dbm;
    }
  }
  // The band's common start is the fit to all APs (prior: 16 dB too weak).
  const std::vector<LearnedP0> learned = calibrator.Learned();
  ASSERT_FALSE(learned.empty());
  EXPECT_EQ(learned[0].ap_index, -1);
  EXPECT_NEAR(learned[0].p0_dbm, MeanTrueP0(), 1.5);
  for (int ap = 0; ap < 12; ++ap) {
    const auto p0 = calibrator.P0(ap, BandFamily::k5g);
    ASSERT_TRUE(p0.has_value());
    EXPECT_NEAR(p0->p0_dbm, TrueP0(ap), 1.0) << "ap " << ap;
    EXPECT_LT(p0->sd_db, 2.0);
  }
  EXPECT_LE(largest_step, options.max_step_db + 1e-9);
}

// P0s learned by an earlier run are used at once, without collecting the band's first levels, and
// what a run learned and restored is learned on as if it had never stopped.
TEST_F(RssiCalibrationTest, RestoredP0sAreUsedAtOnceAndGoOnLearning) {
  RssiCalibrationOptions options;
  RssiCalibrator first(site_, map_, model_, options);
  Rng rng(7);
  double t = 0.0;
  for (int scan = 0; scan < 600; ++scan, t += 3.0) {
    const Eigen::Vector2d p = RandomPoint(rng);
    first.Observe(t, Scan(p, rng), FixAt(p, t - 0.25));
  }
  const std::vector<LearnedP0> saved = first.Learned();
  ASSERT_EQ(saved.size(), 13u);  // the band's and the twelve APs'

  RssiCalibrator restarted(site_, map_, model_, options);
  EXPECT_FALSE(restarted.P0(3, BandFamily::k5g).has_value());
  restarted.Restore(saved);
  for (int ap = 0; ap < 12; ++ap) {
    const auto p0 = restarted.P0(ap, BandFamily::k5g);
    ASSERT_TRUE(p0.has_value()) << "ap " << ap;
    EXPECT_EQ(p0->p0_dbm, first.P0(ap, BandFamily::k5g)->p0_dbm);
    EXPECT_EQ(p0->sd_db, first.P0(ap, BandFamily::k5g)->sd_db);
  }
  EXPECT_EQ(restarted.Learned().size(), saved.size());
  EXPECT_FALSE(restarted.P0(3, BandFamily::k2g4).has_value());  // nothing restored there

  // Only the band's common P0 restored: an AP without its own starts from it.
  RssiCalibrator band_only(site_, map_, model_, options);
  band_only.Restore({saved[0]});
  ASSERT_TRUE(band_only.P0(5, BandFamily::k5g).has_value());
  EXPECT_EQ(band_only.P0(5, BandFamily::k5g)->p0_dbm, saved[0].p0_dbm);
  for (int scan = 0; scan < 300; ++scan, t += 3.0) {
    const Eigen::Vector2d p = RandomPoint(rng);
    band_only.Observe(t, Scan(p, rng), FixAt(p, t - 0.25));
  }
  EXPECT_NEAR(band_only.P0(5, BandFamily::k5g)->p0_dbm, TrueP0(5), 1.0);

  RssiCalibrationOptions off;
  off.enabled = false;
  RssiCalibrator prior(site_, map_, model_, off);
  prior.Restore(saved);
  EXPECT_DOUBLE_EQ(prior.P0(0, BandFamily::k5g)->p0_dbm, -46.7);  // learning is off
}

TEST_F(RssiCalibrationTest, OutlierLevelsDoNotDragTheFit) {
  RssiCalibrator calibrator(site_, map_, model_, RssiCalibrationOptions{});
  Rng rng(11);
  double t = 0.0;
  for (int scan = 0; scan < 600; ++scan, t += 3.0) {
    const Eigen::Vector2d p = RandomPoint(rng);
    calibrator.Observe(t, Scan(p, rng, 6.0, 0.15), FixAt(p, t - 0.25));
  }
  for (int ap = 0; ap < 12; ++ap) {
    EXPECT_NEAR(calibrator.P0(ap, BandFamily::k5g)->p0_dbm, TrueP0(ap), 1.5) << "ap " << ap;
  }
}

TEST_F(RssiCalibrationTest, WithoutFixesTheFloorFindsTheBandsLevel) {
  RssiCalibrator calibrator(site_, map_, model_, RssiCalibrationOptions{});
  Rng rng(3);
  double t = 0.0;
  for (int scan = 0; scan < 40; ++scan, t += 3.0) {
    calibrator.Observe(t, Scan(RandomPoint(rng), rng), std::nullopt);
  }
  const auto p0 = calibrator.P0(5, BandFamily::k5g);
  ASSERT_TRUE(p0.has_value());
  EXPECT_NEAR(p0->p0_dbm, MeanTrueP0(), 2.5);
  // Without confident fixes the band's P0 goes on learning from the floor's scans alone, never
  // from the filter's own fixes (RSSI alone cannot run away with itself), in bounded steps, and
  // more levels bring it nearer. The APs' own P0s are not learned.
  double previous = p0->p0_dbm;
  double largest_step = 0.0;
  for (int scan = 0; scan < 200; ++scan, t += 3.0) {
    const Eigen::Vector2d p = RandomPoint(rng);
    calibrator.Observe(t, Scan(p, rng), FixAt(p, t - 0.25, 12.0));  // not confident
    const double now = calibrator.P0(5, BandFamily::k5g)->p0_dbm;
    largest_step = std::max(largest_step, std::fabs(now - previous));
    previous = now;
  }
  EXPECT_LE(largest_step, RssiCalibrationOptions{}.max_step_db + 1e-9);
  EXPECT_NEAR(calibrator.P0(5, BandFamily::k5g)->p0_dbm, MeanTrueP0(), 1.0);
  const std::vector<LearnedP0> learned = calibrator.Learned();
  ASSERT_EQ(learned.size(), 1u);  // the band's only
  EXPECT_GT(learned[0].n, 2000u);
  EXPECT_EQ(calibrator.P0(3, BandFamily::k5g)->p0_dbm, learned[0].p0_dbm);
}

// A floor smaller than the 4 m lattice (a kiosk's room) is taken whole, cell by cell.
TEST(RssiCalibrationTinyFloorTest, AFloorSmallerThanTheLatticeStillFindsTheBandsLevel) {
  Site site = testing::OpenSite(1.5, 1.5);
  site.aps.push_back(MakeAp("ap", 0.75, 0.75, 2.5, {"a0:00:00:00:00:01"}));
  const GridMap map = *GridMap::Build(site, GridOptions{});
  const RssiModelParams params;
  const RssiModel model(params);
  RssiCalibrator calibrator(site, map, model, RssiCalibrationOptions{});
  Rng rng(2);
  for (int scan = 0; scan < 120; ++scan) {
    const Eigen::Vector3d device(rng.Uniform(0.0, 1.5), rng.Uniform(0.0, 1.5), 1.2);
    const double d = (site.aps[0].position - device).norm();
    const double level = RssiMeanDbm(-30.0, params.exponent, d) + rng.Normal(0.0, 6.0);
    calibrator.Observe(3.0 * scan, {{0, BandFamily::k5g, level}}, std::nullopt);
  }
  ASSERT_TRUE(calibrator.P0(0, BandFamily::k5g).has_value());
  EXPECT_NEAR(calibrator.P0(0, BandFamily::k5g)->p0_dbm, -30.0, 1.5);
}

// A walk that stays in one corner hears its near AP louder and the far ones quieter than the
// whole floor would. Levels heard together come from one place, so the fit takes each scan's
// levels jointly, with that place anywhere on the floor; taken one by one, each with a place of
// its own, a corner's levels read as a quieter band (2.1 dB low here).
TEST_F(RssiCalibrationTest, AWalkInOneCornerStillFindsTheBandsLevel) {
  RssiCalibrator calibrator(site_, map_, model_, RssiCalibrationOptions{});
  Rng rng(9);
  double t = 0.0;
  for (int scan = 0; scan < 240; ++scan, t += 3.0) {
    const Eigen::Vector2d p(rng.Uniform(0.5, 15.0), rng.Uniform(0.5, 12.0));
    calibrator.Observe(t, Scan(p, rng), std::nullopt);
  }
  EXPECT_NEAR(calibrator.P0(5, BandFamily::k5g)->p0_dbm, MeanTrueP0(), 1.0);
}

// Without fixes the band's P0 maximises the scans' likelihood, each scan's levels heard together
// from one place anywhere on the free floor. The calibrator takes the floor about 4 m apart; its
// P0 is within 0.2 dB of the maximum found here by brute force on a 1 m floor from the same scans.
TEST_F(RssiCalibrationTest, TheFloorP0IsTheMaximumOfTheScansLikelihood) {
  RssiCalibrator calibrator(site_, map_, model_, RssiCalibrationOptions{});
  Rng rng(5);
  std::vector<std::vector<RssiLevel>> scans;
  for (double t = 0.0; !calibrator.P0(0, BandFamily::k5g); t += 3.0) {
    scans.push_back(Scan(RandomPoint(rng), rng));
    calibrator.Observe(t, scans.back(), std::nullopt);
  }
  std::vector<Eigen::Vector3d> floor;
  for (int iy = 0; iy < map_.ny(); iy += 2) {
    for (int ix = 0; ix < map_.nx(); ix += 2) {
      if (map_.IsFree(map_.Index(0, iy, ix)))
        floor.emplace_back(map_.CellX(ix), map_.CellY(iy), map_.DeviceZ(0));
    }
  }
  auto nll = [&](double p0) {
    double total = 0.0;
    for (const std::vector<RssiLevel>& scan : scans) {
      std::vector<double> log_joint(floor.size(), 0.0);
      for (size_t c = 0; c < floor.size(); ++c) {
        for (const RssiLevel& level : scan) {
          const double d = (ApPosition(level.ap_index) - floor[c]).norm();
          log_joint[c] += std::log(model_.Density(level.level_dbm, d, p0));
        }
      }
      const double top = *std::max_element(log_joint.begin(), log_joint.end());
      double sum = 0.0;
      for (double l : log_joint) sum += std::exp(l - top);
      total -= top + std::log(sum / static_cast<double>(floor.size()));
    }
    return total;
  };
  const double found = calibrator.P0(0, BandFamily::k5g)->p0_dbm;
  double best = found, best_nll = nll(found);
  for (double p0 = found - 2.0; p0 <= found + 2.0; p0 += 0.05) {
    if (const double value = nll(p0); value < best_nll) best = p0, best_nll = value;
  }
  EXPECT_NEAR(found, best, 0.2);
  EXPECT_NEAR(found, MeanTrueP0(), 2.5);
}

TEST_F(RssiCalibrationTest, WrongFixesMoveAnApsP0OnlyAsFarAsItsBound) {
  RssiCalibrationOptions options;
  RssiCalibrator calibrator(site_, map_, model_, options);
  Rng rng(5);
  double t = 0.0;
  // Fixes always at one corner while the device walks everywhere: the worst EM can be fed.
  for (int scan = 0; scan < 2000; ++scan, t += 3.0) {
    calibrator.Observe(t, Scan(RandomPoint(rng), rng), FixAt({1.0, 1.0}, t - 0.25));
  }
  const double band = calibrator.Learned()[0].p0_dbm;
  for (int ap = 0; ap < 12; ++ap) {
    const double p0 = calibrator.P0(ap, BandFamily::k5g)->p0_dbm;
    EXPECT_TRUE(std::isfinite(p0));
    EXPECT_LE(std::fabs(p0 - band), 3.0 * options.ap_prior_sd_db + 1e-9) << "ap " << ap;
  }
}

}  // namespace
}  // namespace rttloc::core
