#include "core/replay.h"

#include <gtest/gtest.h>

#include <string>

namespace rttloc::core {
namespace {

const char* kGoodReplay =
    R"({"format": "rttloc-replay", "version": 1, "site": "boxstore.site.json", "source": "test"}
{"t": 0.00, "type": "scan", "bss": [{"bssid": "a0:b1:c2:00:00:01", "freq_mhz": 5180, "signal_dbm": -61.0, "ssid": "Store", "ftm_responder": false, "bw_mhz": 20}]}
{"t": 0.25, "type": "range", "results": [{"bssid": "a0:b1:c2:00:00:01", "status": "success", "mode": "one_sided", "freq_mhz": 5180, "bw_mhz": 20, "dist_m": 2641.37, "dist_sd_m": 1.9, "rssi_dbm": -62.5, "attempts": 2, "successes": 2}, {"bssid": "a0:b1:c2:00:00:02", "status": "failed", "reason": "busy", "mode": "one_sided", "freq_mhz": 5260}]}

{"t": 0.25, "type": "truth", "position": [31.5, 12.0, 1.2], "level": 0}
)";

TEST(ReplayTest, ParsesTheDesignExample) {
  auto replay = ParseReplay(kGoodReplay, "walk.replay.jsonl");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  EXPECT_EQ(replay->header.site, "boxstore.site.json");
  ASSERT_EQ(replay->scans.size(), 1u);
  EXPECT_EQ(replay->scans[0].bss[0].freq_mhz, 5180);
  EXPECT_EQ(replay->scans[0].bss[0].ssid, "Store");
  ASSERT_EQ(replay->ranges.size(), 1u);
  const RangeResult& result = replay->ranges[0].results[0];
  EXPECT_EQ(result.status, RangeStatus::kSuccess);
  EXPECT_EQ(result.mode, RangingMode::kOneSided);
  EXPECT_DOUBLE_EQ(result.dist_m, 2641.37);
  EXPECT_DOUBLE_EQ(*result.dist_sd_m, 1.9);
  EXPECT_EQ(result.successes, 2);
  EXPECT_EQ(replay->ranges[0].results[1].status, RangeStatus::kFailed);
  EXPECT_EQ(replay->ranges[0].results[1].reason, "busy");
  ASSERT_EQ(replay->truth.size(), 1u);
  EXPECT_DOUBLE_EQ(replay->truth[0].position.z(), 1.2);
  EXPECT_DOUBLE_EQ(replay->EndTime(), 0.25);
  EXPECT_EQ(ReplaySitePath(*replay, "/data/walks/w.replay.jsonl"),
            std::filesystem::path("/data/walks/boxstore.site.json"));
}

TEST(ReplayTest, WriterRoundTrips) {
  auto replay = ParseReplay(kGoodReplay, "a");
  ASSERT_TRUE(replay.has_value());
  const std::string text = ReplayToText(*replay);
  auto again = ParseReplay(text, "b");
  ASSERT_TRUE(again.has_value()) << again.error().ToString();
  EXPECT_EQ(ReplayToText(*again), text);
  EXPECT_DOUBLE_EQ(again->ranges[0].results[0].dist_m, 2641.37);
  EXPECT_EQ(again->ranges[0].results[1].reason, "busy");
}

TEST(ReplayTest, ScanLastSeenTimesRoundTrip) {
  const char* text =
      R"({"format": "rttloc-replay", "version": 1}
{"t": 2.0, "type": "scan", "bss": [{"bssid": "a0:b1:c2:00:00:01", "freq_mhz": 5180, "signal_dbm": -61.0}, {"bssid": "a0:b1:c2:00:00:02", "freq_mhz": 5180, "signal_dbm": -70.0, "seen_s": 1.25}, {"bssid": "a0:b1:c2:00:00:03", "freq_mhz": 2412, "signal_dbm": -75.0}]}
{"t": 3.0, "type": "scan", "bss": [{"bssid": "a0:b1:c2:00:00:01", "freq_mhz": 5180, "signal_dbm": -60.0}]}
)";
  auto replay = ParseReplay(text, "seen.replay.jsonl");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  // A BSS without its own time was heard at the scan's.
  EXPECT_EQ(replay->scans[0].seen_s, (std::vector<double>{2.0, 1.25, 2.0}));
  EXPECT_TRUE(replay->scans[1].seen_s.empty());
  auto again = ParseReplay(ReplayToText(*replay), "again");
  ASSERT_TRUE(again.has_value()) << again.error().ToString();
  EXPECT_EQ(again->scans[0].seen_s, replay->scans[0].seen_s);
  EXPECT_TRUE(again->scans[1].seen_s.empty());

  std::string later = text;
  const std::string seen = "\"seen_s\": 1.25";
  later.replace(later.find(seen), seen.size(), "\"seen_s\": 2.50");
  auto rejected = ParseReplay(later, "later.replay.jsonl");
  ASSERT_FALSE(rejected.has_value());
  EXPECT_NE(rejected.error().ToString().find("later.replay.jsonl:2"), std::string::npos)
      << rejected.error().ToString();
  EXPECT_NE(rejected.error().ToString().find("bss[1].seen_s"), std::string::npos)
      << rejected.error().ToString();
}

void ExpectRejected(const std::string& from, const std::string& to,
                    std::initializer_list<const char*> want) {
  std::string text = kGoodReplay;
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  auto replay = ParseReplay(text, "bad.replay.jsonl");
  ASSERT_FALSE(replay.has_value()) << "accepted: " << to;
  const std::string message = replay.error().ToString();
  for (const char* fragment : want) {
    EXPECT_NE(message.find(fragment), std::string::npos) << message << " lacks " << fragment;
  }
}

// rttlocd --record writes which Wi-Fi device the events after a device line come from.
TEST(ReplayTest, DeviceEventsRoundTripAndTheFirstIsTheDeviceTheRecordingStartsWith) {
  const char* text =
      R"({"format": "rttloc-replay", "version": 1}
{"t": 1.0, "type": "device", "device": "iwlwifi 72.daa05125.0"}
{"t": 1.0, "type": "scan", "bss": [{"bssid": "a0:b1:c2:00:00:01", "freq_mhz": 5180, "signal_dbm": -61.0}]}
{"t": 9.5, "type": "device", "device": "ath11k_pci WLAN.HSP.1.1"}
{"t": 10.0, "type": "scan", "bss": [{"bssid": "a0:b1:c2:00:00:01", "freq_mhz": 5180, "signal_dbm": -60.0}]}
)";
  auto replay = ParseReplay(text, "swap.replay.jsonl");
  ASSERT_TRUE(replay.has_value()) << replay.error().ToString();
  EXPECT_EQ(replay->devices, (std::vector<DeviceEvent>{{1.0, "iwlwifi 72.daa05125.0"},
                                                       {9.5, "ath11k_pci WLAN.HSP.1.1"}}));
  EXPECT_EQ(replay->FirstDevice(), "iwlwifi 72.daa05125.0");
  EXPECT_DOUBLE_EQ(replay->EndTime(), 10.0);
  const std::string written = ReplayToText(*replay);
  auto again = ParseReplay(written, "again");
  ASSERT_TRUE(again.has_value()) << again.error().ToString();
  EXPECT_EQ(again->devices, replay->devices);
  // At equal t the device line goes first: the scan is that device's.
  EXPECT_LT(written.find("\"device\":\"iwlwifi"), written.find("\"type\":\"scan\""));

  // A device line after the first scan does not say what the recording started with.
  Replay late = *replay;
  late.devices.erase(late.devices.begin());
  EXPECT_EQ(late.FirstDevice(), "");
  late.devices.clear();
  EXPECT_EQ(late.FirstDevice(), "");
}

TEST(ReplayTest, RejectsBadInputNamingFileLineAndKey) {
  ExpectRejected("\"rttloc-replay\"", "\"rttloc-site\"", {"bad.replay.jsonl:1", "format"});
  ExpectRejected("\"version\": 1", "\"version\": 3", {"bad.replay.jsonl:1", "version"});
  ExpectRejected("\"t\": 0.00", "\"t\": 0.50", {"bad.replay.jsonl:3", "out of order"});
  ExpectRejected("\"type\": \"scan\"", "\"type\": \"beacon\"", {":2", "unknown event type"});
  ExpectRejected(
      "\"type\": \"scan\", \"bss\": [{\"bssid\": \"a0:b1:c2:00:00:01\", \"freq_mhz\": 5180, "
      "\"signal_dbm\": -61.0, \"ssid\": \"Store\", \"ftm_responder\": false, \"bw_mhz\": 20}]",
      "\"type\": \"device\", \"device\": \"\"", {":2", "device", "driver and firmware"});
  ExpectRejected(
      "\"type\": \"scan\", \"bss\": [{\"bssid\": \"a0:b1:c2:00:00:01\", \"freq_mhz\": 5180, "
      "\"signal_dbm\": -61.0, \"ssid\": \"Store\", \"ftm_responder\": false, \"bw_mhz\": 20}]",
      "\"type\": \"device\"", {":2", "device", "missing"});
  ExpectRejected("\"freq_mhz\": 5180, \"signal", "\"freq_mhz\": -5, \"signal",
                 {":2", "bss[0].freq_mhz"});
  ExpectRejected("\"signal_dbm\": -61.0", "\"signal_dbm\": \"loud\"", {":2", "bss[0].signal_dbm"});
  ExpectRejected("\"bssid\": \"a0:b1:c2:00:00:01\", \"status\"", "\"bssid\": \"nope\", \"status\"",
                 {":3", "results[0].bssid", "MAC"});
  ExpectRejected("\"status\": \"success\"", "\"status\": \"ok\"", {":3", "results[0].status"});
  ExpectRejected("\"mode\": \"one_sided\", \"freq_mhz\": 5180",
                 "\"mode\": \"sideways\", \"freq_mhz\": 5180", {":3", "results[0].mode"});
  ExpectRejected("\"dist_m\": 2641.37, ", "", {":3", "results[0].dist_m", "missing"});
  ExpectRejected("\"dist_sd_m\": 1.9", "\"dist_sd_m\": -1.9", {":3", "dist_sd_m"});
  ExpectRejected("\"attempts\": 2, \"successes\": 2", "\"attempts\": 2, \"successes\": 3",
                 {":3", "successes"});
  ExpectRejected("\"rssi_dbm\": -62.5,", "\"rssi_dbm\": -62.5, \"snr\": 3,",
                 {":3", "results[0].snr", "unknown key"});
  ExpectRejected("\"position\": [31.5, 12.0, 1.2]", "\"position\": [31.5]", {":5", "position"});
  ExpectRejected("\"level\": 0}", "\"level\": 0, \"who\": 1}", {":5", "who", "unknown key"});
  ExpectRejected("\"type\": \"truth\"", "\"type\": \"truth\",", {":5", "invalid JSON"});
}

TEST(ReplayTest, RejectsEmptyFiles) {
  auto replay = ParseReplay("\n\n", "empty.jsonl");
  ASSERT_FALSE(replay.has_value());
  EXPECT_NE(replay.error().message.find("empty.jsonl"), std::string::npos);
}

}  // namespace
}  // namespace rttloc::core
