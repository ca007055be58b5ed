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

// A device whose identity the test sets, as nl80211's is read when it chooses an interface.
class ScriptedDevice final : public DeviceRadio {
 public:
  ScriptedRadio radio;
  std::optional<DeviceIdentity> identity;
  RadioCapabilities Capabilities() const override { return radio.Capabilities(); }
  Result<void> StartRanging(const RangeRequest& r, double t) override {
    return radio.StartRanging(r, t);
  }
  Result<void> StartScan(double t) override { return radio.StartScan(t); }
  bool RangingInFlight() const override { return false; }
  std::optional<double> NextEventTime() const override { return std::nullopt; }
  std::vector<RadioEvent> Poll(double t) override { return radio.Poll(t); }
  bool Finished() const override { return false; }
  std::vector<int> Fds() const override { return {}; }
  void OnReadable(int, double) override {}
  std::vector<DeviceInfo> Devices() const override { return {}; }
  RadioHealth Health() const override { return {}; }
  std::optional<DeviceIdentity> Identity() const override { return identity; }
};

TEST(RecordingRadioTest, EachWifiDevicesEventsFollowADeviceLine) {
  ScriptedDevice inner;
  std::ostringstream out;
  RecordingRadio recorder(inner, out, ReplayHeader{});
  ScanEvent scan;
  scan.t_s = 4.0;
  inner.radio.next = {scan};
  recorder.Poll(4.0);  // no interface chosen yet: no device line
  inner.identity = DeviceIdentity{"iwlwifi 72.daa05125.0", ""};
  scan.t_s = 7.0;
  inner.radio.next = {scan};
  recorder.Poll(7.1);
  scan.t_s = 10.0;
  inner.radio.next = {scan};
  recorder.Poll(10.0);  // the same device: no line
  inner.identity = DeviceIdentity{"", "ETHTOOL_GDRVINFO on wlan3: refused"};
  scan.t_s = 12.0;
  inner.radio.next = {scan};
  recorder.Poll(12.0);  // a device that does not say: nothing to write
  inner.identity = DeviceIdentity{"ath11k_pci WLAN.HSP.1.1", ""};
  recorder.Poll(15.0);  // chosen, no event yet: the line is stamped with the poll's time

  auto replay = ParseReplay(out.str(), "recorded");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  EXPECT_EQ(replay->devices, (std::vector<DeviceEvent>{{7.0, "iwlwifi 72.daa05125.0"},
                                                       {15.0, "ath11k_pci WLAN.HSP.1.1"}}));
  EXPECT_EQ(replay->scans.size(), 4u);
  EXPECT_EQ(replay->FirstDevice(), "");  // the first scan came before any device was known
}

TEST(RecordingRadioTest, ARadioThatIsNoDeviceIsTheDeviceItIsNamed) {
  ScriptedRadio inner;  // the simulator
  std::ostringstream out;
  RecordingRadio recorder(inner, out, ReplayHeader{}, "rttloc sim");
  ScanEvent scan;
  scan.t_s = 2.0;
  inner.next = {scan};
  recorder.Poll(2.5);
  scan.t_s = 5.0;
  inner.next = {scan};
  recorder.Poll(5.0);
  auto replay = ParseReplay(out.str(), "recorded");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  EXPECT_EQ(replay->devices, (std::vector<DeviceEvent>{{2.0, "rttloc sim"}}));
  EXPECT_EQ(replay->FirstDevice(), "rttloc sim");
  EXPECT_EQ(recorder.Identity(), (DeviceIdentity{"rttloc sim", ""}));  // as it records it
}

}  // namespace
}  // namespace rttloc::core
