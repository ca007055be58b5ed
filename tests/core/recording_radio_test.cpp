#include "core/recording_radio.h"

#include <gtest/gtest.h>

#include <sstream>

namespace rttloc::core {
namespace {

// A radio that hands out scripted events.
class ScriptedRadio final : public Radio {
 public:
  std::vector<RadioEvent> next;
  int scans = 0;
  RadioCapabilities Capabilities() const override {
    RadioCapabilities c;
    c.max_peers = 3;
    return c;
  }
  Result<void> StartRanging(const RangeRequest&, double) override { return Ok(); }
  Result<void> StartScan(double) override {
    ++scans;
    return Ok();
  }
  bool RangingInFlight() const override { return false; }
  std::optional<double> NextEventTime() const override { return 4.5; }
  std::vector<RadioEvent> Poll(double) override { return std::exchange(next, {}); }
  bool Finished() const override { return false; }
};

TEST(RecordingRadioTest, WritesWhatThePollsReturnAsAReplayThatParsesBack) {
  ScriptedRadio inner;
  std::ostringstream out;
  RecordingRadio recorder(inner, out, ReplayHeader{"room.site.json", "rttlocd --record (test)"});
  ScanEvent scan;
  scan.t_s = 10.0;
  scan.bss.push_back({*ParseMac("02:00:00:00:00:00"), 2412, -30.0, "rttloc-ap0", true, 20});
  scan.seen_s = {9.2};  // nl80211's last-seen time: a level cached from an earlier scan
  RangeEvent range;
  range.t_s = 10.5;
  RangeResult r;
  r.bssid = *ParseMac("02:00:00:00:00:00");
  r.status = RangeStatus::kSuccess;
  r.freq_mhz = 2412;
  r.dist_m = 5.0;
  r.dist_sd_m = 0.3;
  r.rssi_dbm = -45.0;
  r.attempts = 2;
  r.successes = 2;
  range.results.push_back(r);
  inner.next = {scan, range};
  EXPECT_EQ(recorder.Poll(11.0).size(), 2u);  // passed through
  EXPECT_EQ(recorder.events_written(), 2u);
  EXPECT_TRUE(recorder.StartScan(11.0).has_value());
  EXPECT_EQ(inner.scans, 1);
  EXPECT_EQ(recorder.Capabilities().max_peers, 3);
  EXPECT_EQ(recorder.NextEventTime(), 4.5);
  EXPECT_TRUE(recorder.Fds().empty());  // not a DeviceRadio underneath

  auto replay = ParseReplay(out.str(), "recorded");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  EXPECT_EQ(replay->header.site, "room.site.json");
  ASSERT_EQ(replay->scans.size(), 1u);
  EXPECT_EQ(replay->scans[0].bss[0].ssid, "rttloc-ap0");
  EXPECT_EQ(replay->scans[0].seen_s, std::vector<double>{9.2});
  ASSERT_EQ(replay->ranges.size(), 1u);
  EXPECT_DOUBLE_EQ(replay->ranges[0].results[0].dist_m, 5.0);
  EXPECT_EQ(replay->ranges[0].results[0].mode, RangingMode::kTwoSided);
}

TEST(RecordingRadioTest, KeepsTheFileInTimeOrderWhenAMeasurementIsStampedEarlier) {
  ScriptedRadio inner;
  std::ostringstream out;
  RecordingRadio recorder(inner, out, ReplayHeader{});
  ScanEvent scan;
  scan.t_s = 20.0;
  RangeEvent range;
  range.t_s = 19.98;  // HOST_TIME of a measurement that ended as the scan was read
  inner.next = {scan, range};
  recorder.Poll(20.0);
  auto replay = ParseReplay(out.str(), "recorded");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  ASSERT_EQ(replay->ranges.size(), 1u);
  EXPECT_DOUBLE_EQ(replay->ranges[0].t_s, 20.0);
}

}  // namespace
}  // namespace rttloc::core
