// Accuracy regressions through the whole pipeline. On a real venue (rtt-walks Laboratory,
// two-sided FTM), the default engine configuration, with offsets calibrated on one circle (two
// walks) and evaluated on the other eight, must stay at its measured accuracy with a margin, and
// beat the robust least-squares baseline as the acceptance in BENCHMARKS.md says. Measured when
// written: grid median 0.98 m, p90 1.92 m; wls median 1.27 m, p90 2.80 m. And at a site without
// offsets a simulated device standing still must stay near its place, and one that ranges slowly
// must learn from its fixes (below).
#include <gtest/gtest.h>

#include <memory>
#include <sstream>

#include "core/calibration.h"
#include "core/evaluation.h"
#include "core/import/rtt_walks.h"
#include "core/replay.h"
#include "core/replay_session.h"
#include "core/sim/dense_replay.h"
#include "core/sim/scenario.h"
#include "core/sim/sim_world.h"

namespace rttloc::core {
namespace {

struct Outcome {
  ErrorStats grid;
  ErrorStats wls;
};

Outcome EvaluateLaboratory() {
  auto venue = ImportRttWalksVenue(std::string(RTTLOC_DATA_DIR) + "/rtt-walks/Laboratory", {});
  EXPECT_TRUE(venue.has_value()) << venue.error().ToString();
  if (!venue) return {};
  const PipelineOptions defaults;
  std::vector<CalibrationSample> calibration;
  std::vector<const Replay*> evaluation;
  for (const RttWalk& walk : venue->walks) {
    if (walk.relative.rfind("1/", 0) == 0) {
      auto samples =
          CollectCalibrationSamples(venue->site, walk.replay, defaults.grid.device_height_m);
      calibration.insert(calibration.end(), samples.begin(), samples.end());
    } else {
      evaluation.push_back(&walk.replay);
    }
  }
  EXPECT_EQ(evaluation.size(), 8u);
  // Each method gets its own calibration from the same two walks: the grid the maximum-likelihood
  // offset under its observation model, least squares the median excess.
  Site grid_site = venue->site, wls_site = venue->site;
  const OneSidedModel one_sided(defaults.one_sided);
  const TwoSidedRatioModel two_sided(defaults.two_sided);
  for (const OffsetFit& fit : FitOffsets(calibration, one_sided, two_sided)) {
    grid_site.offsets.push_back({fit.key, fit.offset_m});
  }
  for (const OffsetFit& fit : MedianOffsets(calibration)) {
    wls_site.offsets.push_back({fit.key, fit.offset_m});
  }
  auto run = [&](const Site& site, PositionMethod method) {
    PipelineOptions options = defaults;
    options.method = method;
    std::vector<double> errors;
    for (const Replay* replay : evaluation) {
      auto session = ReplaySession::Create(site, *replay, options, LocatorOptions{});
      EXPECT_TRUE(session.has_value());
      if (!session) continue;
      (*session)->RunToEnd();
      const auto more = (*session)->Errors();
      errors.insert(errors.end(), more.begin(), more.end());
    }
    return ComputeErrorStats(errors);
  };
  return {run(grid_site, PositionMethod::kGrid), run(wls_site, PositionMethod::kWls)};
}

TEST(ReplayRegressionTest, LaboratoryGridKeepsItsAccuracyAndBeatsTheBaseline) {
  const Outcome outcome = EvaluateLaboratory();
  ASSERT_GT(outcome.grid.count, 6000u);
  ASSERT_GT(outcome.wls.count, 6000u);
  EXPECT_LT(outcome.grid.median, 1.15);
  EXPECT_LT(outcome.grid.p90, 2.25);
  EXPECT_LE(outcome.grid.median, 0.85 * outcome.wls.median);
  EXPECT_LE(outcome.grid.p90, 0.8 * outcome.wls.p90);
  std::printf("grid median %.2f p90 %.2f (%zu fixes); wls median %.2f p90 %.2f (%zu fixes)\n",
              outcome.grid.median, outcome.grid.p90, outcome.grid.count, outcome.wls.median,
              outcome.wls.p90, outcome.wls.count);
}

// The simulated world's replay with `options`, run to its end at the world's site without its
// offsets (nullptr, with a test failure, if any step fails).
std::unique_ptr<ReplaySession> RunWithoutOffsets(const SimWorld& world,
                                                 const DenseReplayOptions& options) {
  std::ostringstream text;
  if (auto written = WriteDenseReplay(world, options, text); !written) {
    ADD_FAILURE() << written.error().ToString();
    return nullptr;
  }
  auto replay = ParseReplay(text.str(), "sim.replay.jsonl");
  if (!replay) {
    ADD_FAILURE() << replay.error().ToString();
    return nullptr;
  }
  Site site = world.scenario().site;
  site.offsets.clear();
  auto session = ReplaySession::Create(site, *replay, PipelineOptions{}, LocatorOptions{});
  if (!session) {
    ADD_FAILURE() << session.error().ToString();
    return nullptr;
  }
  (*session)->RunToEnd();
  return std::move(*session);
}

// A device that stands still from its first minute at a site without offsets (one-sided, the
// simulated box store's known point of `rttloc simulate --survey 1 --seed 2`, 120 s): the joint
// start, each epoch with a place of its own, put the main vendor's 2g4 offset metres low, and the
// fixes then slid out towards the floor's edge. The still start fits one place to the epochs
// instead. Measured when written: median 1.44 m over the last minute (35.95 m before).
TEST(ReplayRegressionTest, AStillDeviceAtASiteWithoutOffsetsStaysNearItsPlace) {
  constexpr uint64_t kSeed = 2;
  const SimWorld world(MakeBoxStore(), kSeed);
  DenseReplayOptions options;
  options.seed = kSeed;
  options.walk = 1001;  // as rttloc simulate's survey
  options.stops = KnownPointStops(world.scenario(), 1, kSeed, 120.0);
  const std::unique_ptr<ReplaySession> session = RunWithoutOffsets(world, options);
  ASSERT_NE(session, nullptr);
  std::vector<double> last_minute;
  for (const ScoredFix& fix : session->fixes()) {
    if (fix.truth && fix.fix.t_s >= 60.0) last_minute.push_back(fix.error_m);
  }
  ASSERT_GT(last_minute.size(), 200u);
  const double median_m = Median(last_minute);
  std::printf("still device: median %.2f m over the last minute\n", median_m);
  EXPECT_LT(median_m, 5.0);
}

// A NIC that ranges every 1.25 s (one-sided, the simulated box store's seed 1, a 300 s walk) at a
// site without offsets. While fixes were learned from only when at most 1 s old (and within 5 m),
// none was, and the main vendor's offsets stayed as the floor start left them. Measured when
// written: median 4.78 m, every main key learned from fixes; 6.29 m and none before; 4.29 m with
// the site's offsets.
TEST(ReplayRegressionTest, ASlowNicAtASiteWithoutOffsetsLearnsFromItsFixes) {
  constexpr uint64_t kSeed = 1;
  const SimWorld world(MakeBoxStore(), kSeed);
  DenseReplayOptions options;
  options.seed = kSeed;
  options.range_period_s = 1.25;
  const std::unique_ptr<ReplaySession> session = RunWithoutOffsets(world, options);
  ASSERT_NE(session, nullptr);
  const std::vector<double> errors = session->Errors();
  ASSERT_GT(errors.size(), 200u);
  size_t main_keys = 0, learned = 0;
  for (const LearnedOffset& offset : session->pipeline().Offsets()) {
    if (offset.key.oui.ToString() != "a0:b1:c2" || offset.key.mode != RangingMode::kOneSided) {
      continue;
    }
    ++main_keys;
    if (offset.source == OffsetSource::kLearned) ++learned;
  }
  const double median_m = Median(errors);
  std::printf("slow NIC: median %.2f m; %zu of %zu main keys learned from fixes\n", median_m,
              learned, main_keys);
  EXPECT_GE(main_keys, 3u);
  EXPECT_EQ(learned, main_keys);
  EXPECT_LT(median_m, 5.5);
}

}  // namespace
}  // namespace rttloc::core
