#include "core/replay_session.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::Mac;

constexpr const char* kBssids[] = {"00:00:00:00:00:01", "00:00:00:00:00:02", "00:00:00:00:00:03"};

// Ten seconds at (5, 5) of a 20 m square, three APs answering two-sided ranges every 0.25 s.
Replay StillReplay() {
  const Eigen::Vector2d positions[] = {{0.0, 0.0}, {20.0, 0.0}, {0.0, 20.0}};
  Replay replay;
  for (int i = 0; i < 40; ++i) {
    const double t_s = 0.25 * i;
    if (i % 4 == 0) {
      ScanEvent scan;
      scan.t_s = t_s;
      for (const char* bssid : kBssids) scan.bss.push_back({Mac(bssid), 5180, -50.0, "", true, 80});
      replay.scans.push_back(scan);
    }
    RangeEvent range;
    range.t_s = t_s + 0.1;
    for (int ap = 0; ap < 3; ++ap) {
      RangeResult result;
      result.bssid = Mac(kBssids[ap]);
      result.status = RangeStatus::kSuccess;
      result.mode = RangingMode::kTwoSided;
      result.freq_mhz = 5180;
      result.bw_mhz = 80;
      result.dist_m = (positions[ap] - Eigen::Vector2d(5.0, 5.0)).norm();
      range.results.push_back(result);
    }
    replay.ranges.push_back(range);
  }
  return replay;
}

Site ThreeApSite() {
  Site site = testing::OpenSite(20.0, 20.0);
  site.aps = {testing::MakeAp("a", 0.0, 0.0, 0.0, {kBssids[0]}),
              testing::MakeAp("b", 20.0, 0.0, 0.0, {kBssids[1]}),
              testing::MakeAp("c", 0.0, 20.0, 0.0, {kBssids[2]})};
  return site;
}

// rttloc evaluate stops where a recording changes Wi-Fi device, to keep offsets per device as
// rttlocd does: after the step that reads the device line, and not before.
TEST(ReplaySessionTest, RunToDeviceChangeStopsAfterTheStepThatReadsTheChange) {
  Replay replay = StillReplay();
  replay.devices = {{0.0, "iwlwifi 72.daa05125.0"}, {4.0, "ath11k_pci WLAN.HSP.1.1"}};
  auto session = ReplaySession::Create(ThreeApSite(), replay, PipelineOptions{}, LocatorOptions{});
  ASSERT_TRUE(session.has_value()) << session.error().ToString();
  EXPECT_EQ((*session)->device(), "iwlwifi 72.daa05125.0");
  ASSERT_TRUE((*session)->RunToDeviceChange());
  EXPECT_EQ((*session)->device(), "ath11k_pci WLAN.HSP.1.1");
  EXPECT_GE((*session)->now_s(), 4.0);
  EXPECT_LT((*session)->now_s(), 4.5);
  const size_t fixes_at_change = (*session)->fixes().size();
  EXPECT_GT(fixes_at_change, 0u);
  EXPECT_FALSE((*session)->RunToDeviceChange());  // the end
  EXPECT_GT((*session)->fixes().size(), fixes_at_change);
  EXPECT_GE((*session)->now_s(), 9.75);
}

TEST(ReplaySessionTest, ARecordingOfOneDeviceRunsToItsEnd) {
  auto session =
      ReplaySession::Create(ThreeApSite(), StillReplay(), PipelineOptions{}, LocatorOptions{});
  ASSERT_TRUE(session.has_value()) << session.error().ToString();
  EXPECT_EQ((*session)->device(), "");
  EXPECT_FALSE((*session)->RunToDeviceChange());
  EXPECT_GE((*session)->now_s(), 9.75);
  ASSERT_FALSE((*session)->fixes().empty());
  EXPECT_LT(((*session)->fixes().back().fix.position_m - Eigen::Vector2d(5.0, 5.0)).norm(), 1.0);
}

}  // namespace
}  // namespace rttloc::core
