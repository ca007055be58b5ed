#include "core/replay_radio.h"

#include <gtest/gtest.h>

#include "tests/core/test_sites.h"

namespace rttloc::core {
namespace {

using testing::Mac;

RangeResult Success(const char* bssid, double dist_m, int freq_mhz = 5180) {
  RangeResult result;
  result.bssid = Mac(bssid);
  result.status = RangeStatus::kSuccess;
  result.mode = RangingMode::kTwoSided;
  result.freq_mhz = freq_mhz;
  result.dist_m = dist_m;
  return result;
}

Replay MakeReplay() {
  Replay replay;
  replay.scans = {{0.0, {{Mac("00:00:00:00:00:01"), 5180, -50.0, "", true, 80}}, {}},
                  {3.0, {{Mac("00:00:00:00:00:02"), 5180, -60.0, "", true, 80}}, {}}};
  replay.ranges = {{0.5, {Success("00:00:00:00:00:01", 3.0), Success("00:00:00:00:00:02", 4.0)}},
                   {1.0, {Success("00:00:00:00:00:01", 3.1)}},
                   {1.5, {Success("00:00:00:00:00:02", 4.2)}}};
  return replay;
}

RangeRequest Request(std::initializer_list<const char*> bssids) {
  RangeRequest request;
  for (const char* bssid : bssids) {
    RangeTarget target;
    target.bssid = Mac(bssid);
    target.freq_mhz = 5180;
    request.targets.push_back(target);
  }
  return request;
}

TEST(ReplayRadioTest, CapabilitiesFollowTheRecording) {
  ReplayRadio radio(MakeReplay());
  EXPECT_TRUE(radio.Capabilities().two_sided);
  EXPECT_FALSE(radio.Capabilities().one_sided);
  EXPECT_FALSE(radio.Capabilities().can_range_dfs);
  Replay dfs = MakeReplay();
  dfs.ranges[0].results[0].freq_mhz = 5500;
  EXPECT_TRUE(ReplayRadio(dfs).Capabilities().can_range_dfs);
}

// The device is the recording's from its first line, and changes once its next line is polled.
TEST(ReplayRadioTest, TheDeviceFollowsTheRecordingsDeviceEvents) {
  EXPECT_EQ(ReplayRadio(MakeReplay()).device(), "");  // the recording does not say
  Replay replay = MakeReplay();
  replay.devices = {{0.0, "iwlwifi 72.daa05125.0"}, {1.2, "ath11k_pci WLAN.HSP.1.1"}};
  ReplayRadio radio(replay);
  EXPECT_EQ(radio.device(), "iwlwifi 72.daa05125.0");  // before any poll
  radio.Poll(1.0);
  EXPECT_EQ(radio.device(), "iwlwifi 72.daa05125.0");
  radio.Poll(1.2);
  EXPECT_EQ(radio.device(), "ath11k_pci WLAN.HSP.1.1");

  replay.devices = {{1.2, "ath11k_pci WLAN.HSP.1.1"}};  // after the first scan: unknown until then
  ReplayRadio late(replay);
  EXPECT_EQ(late.device(), "");
  late.Poll(2.0);
  EXPECT_EQ(late.device(), "ath11k_pci WLAN.HSP.1.1");
}

TEST(ReplayRadioTest, ScansArriveAtTheirTimesOnTheirOwn) {
  ReplayRadio radio(MakeReplay());
  EXPECT_EQ(radio.NextEventTime(), 0.0);
  auto events = radio.Poll(0.0);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<ScanEvent>(events[0]));
  EXPECT_EQ(radio.NextEventTime(), 3.0);
  EXPECT_TRUE(radio.Poll(2.9).empty());
  EXPECT_TRUE(radio.StartScan(1.0).has_value());
}

TEST(ReplayRadioTest, AnswersWithTheFirstRangeEventAtOrAfterTheRequest) {
  ReplayRadio radio(MakeReplay());
  radio.Poll(0.0);
  ASSERT_TRUE(
      radio.StartRanging(Request({"00:00:00:00:00:02", "00:00:00:00:00:09"}), 0.6).has_value());
  EXPECT_TRUE(radio.RangingInFlight());
  EXPECT_EQ(radio.NextEventTime(), 1.0);  // the 0.5 event is before the request
  auto busy = radio.StartRanging(Request({"00:00:00:00:00:01"}), 0.7);
  ASSERT_FALSE(busy.has_value());
  EXPECT_EQ(busy.error().code, ErrorCode::kBusy);
  auto events = radio.Poll(1.0);
  ASSERT_EQ(events.size(), 1u);
  const auto& answer = std::get<RangeEvent>(events[0]);
  EXPECT_DOUBLE_EQ(answer.t_s, 1.0);
  ASSERT_EQ(answer.results.size(), 2u);  // one per requested target, none unrequested
  EXPECT_EQ(answer.results[0].bssid, Mac("00:00:00:00:00:02"));
  EXPECT_EQ(answer.results[0].status, RangeStatus::kNoResponse);  // absent at t = 1.0
  EXPECT_EQ(answer.results[1].status, RangeStatus::kNoResponse);
  // An event is used once: the next request at 1.0 gets t = 1.5.
  ASSERT_TRUE(radio.StartRanging(Request({"00:00:00:00:00:02"}), 1.0).has_value());
  events = radio.Poll(1.5);
  const auto& next = std::get<RangeEvent>(events.at(0));
  EXPECT_DOUBLE_EQ(next.t_s, 1.5);
  EXPECT_EQ(next.results.at(0).status, RangeStatus::kSuccess);
  EXPECT_DOUBLE_EQ(next.results.at(0).dist_m, 4.2);
}

TEST(ReplayRadioTest, RequestAtAnEventsTimeGetsThatEventAndTheEndIsReported) {
  ReplayRadio radio(MakeReplay());
  ASSERT_TRUE(radio.StartRanging(Request({"00:00:00:00:00:01"}), 0.5).has_value());
  auto events = radio.Poll(0.5);
  EXPECT_DOUBLE_EQ(std::get<RangeEvent>(events.back()).results.at(0).dist_m, 3.0);
  auto late = radio.StartRanging(Request({"00:00:00:00:00:01"}), 2.0);
  ASSERT_FALSE(late.has_value());
  EXPECT_EQ(late.error().code, ErrorCode::kNotFound);
  radio.Poll(10.0);
  EXPECT_TRUE(radio.Finished());
}

}  // namespace
}  // namespace rttloc::core
