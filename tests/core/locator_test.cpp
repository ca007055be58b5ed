#include "core/locator.h"

#include <gtest/gtest.h>

#include "core/replay_radio.h"
#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::Mac;
using testing::MakeAp;

// A recording with a scan every 3 s and dense range events every 0.25 s for 10 s.
Replay DenseReplay(const Site& site) {
  Replay replay;
  const Eigen::Vector3d device(5, 5, 1.2);
  for (double t = 0.0; t < 10.0; t += 3.0) {
    ScanEvent scan;
    scan.t_s = t;
    for (const SiteAp& ap : site.aps) scan.bss.push_back({ap.bssids[0], 5180, -60, "", true, 80});
    replay.scans.push_back(scan);
  }
  for (int k = 0; k < 40; ++k) {
    RangeEvent event;
    event.t_s = 0.25 * k;
    for (const SiteAp& ap : site.aps) {
      RangeResult result;
      result.bssid = ap.bssids[0];
      result.status = RangeStatus::kSuccess;
      result.freq_mhz = 5180;
      result.dist_m = 1.05 * (ap.position - device).norm();
      event.results.push_back(result);
    }
    replay.ranges.push_back(event);
  }
  return replay;
}

Site ThreeAps() {
  Site site = testing::OpenSite(10, 10);
  site.aps = {MakeAp("a", 0, 0, 2, {"aa:00:00:00:00:01"}),
              MakeAp("b", 10, 0, 2, {"aa:00:00:00:00:02"}),
              MakeAp("c", 5, 10, 2, {"aa:00:00:00:00:03"})};
  return site;
}

TEST(LocatorTest, RunsAReplayToTheEndAtTheUpdateRate) {
  const Site site = ThreeAps();
  auto pipeline = Pipeline::Create(site, PipelineOptions{});
  ReplayRadio radio(DenseReplay(site));
  LocatorOptions options;
  options.rate_hz = 2.0;  // half the recording's rate: every other event is used
  double clock = 0.0;
  Locator locator(**pipeline, radio, options, [&clock]() { return clock += 1.0; });
  size_t fixes = 0, requests = 0, timed = 0;
  double last_t = -1.0;
  int steps = 0;
  while (auto wakeup = locator.NextWakeup()) {
    ASSERT_GE(*wakeup, last_t);
    last_t = *wakeup;
    const LocatorStep step = locator.Advance(*wakeup);
    for (const Fix& fix : step.fixes)
      EXPECT_LT((fix.position_m - Eigen::Vector2d(5, 5)).norm(), 1.5);
    fixes += step.fixes.size();
    requests += step.requests;
    timed += step.update_ms.size();
    EXPECT_TRUE(step.errors.empty());
    ASSERT_LT(++steps, 1000);
  }
  EXPECT_TRUE(locator.Finished());
  EXPECT_EQ(fixes, 20u);  // t = 0, 0.5, ..., 9.5
  EXPECT_EQ(requests, 20u);
  EXPECT_EQ(timed, 20u);
}

TEST(LocatorTest, NeverHasTwoRequestsInFlight) {
  const Site site = ThreeAps();
  auto pipeline = Pipeline::Create(site, PipelineOptions{});
  Replay replay = DenseReplay(site);
  // Thin the recording to one event a second: requests at 4 Hz must wait for each answer.
  std::vector<RangeEvent> sparse;
  for (size_t k = 0; k < replay.ranges.size(); k += 4) sparse.push_back(replay.ranges[k]);
  replay.ranges = sparse;
  ReplayRadio radio(replay);
  Locator locator(**pipeline, radio, LocatorOptions{});
  size_t fixes = 0;
  int steps = 0;
  while (auto wakeup = locator.NextWakeup()) {
    const LocatorStep step = locator.Advance(*wakeup);
    for (const Error& error : step.errors) ADD_FAILURE() << error.ToString();
    fixes += step.fixes.size();
    ASSERT_LT(++steps, 1000);
  }
  EXPECT_EQ(fixes, 10u);
}

// A recording of APs the site does not have (the wrong site for it) gives no request to answer:
// the run must still end with the recording, not tick on for ever.
TEST(LocatorTest, EndsARecordingOfApsTheSiteDoesNotHave) {
  const Site site = ThreeAps();
  Site other = ThreeAps();
  other.aps[0].bssids = {Mac("bb:00:00:00:00:01")};
  other.aps[1].bssids = {Mac("bb:00:00:00:00:02")};
  other.aps[2].bssids = {Mac("bb:00:00:00:00:03")};
  auto pipeline = Pipeline::Create(site, PipelineOptions{});
  ReplayRadio radio(DenseReplay(other));
  Locator locator(**pipeline, radio, LocatorOptions{});
  double last_s = 0.0;
  int steps = 0;
  while (auto wakeup = locator.NextWakeup()) {
    last_s = *wakeup;
    const LocatorStep step = locator.Advance(*wakeup);
    EXPECT_TRUE(step.fixes.empty());
    ASSERT_LT(++steps, 1000) << "still running at t = " << last_s << " s";
  }
  EXPECT_LE(last_s, 10.5);  // the recording's last range is at 9.75 s
}

}  // namespace
}  // namespace rttloc::core
