#include "nl80211/nl80211_radio.h"

#include <gtest/gtest.h>
#include <linux/nl80211.h>

#include <cmath>

#include "tests/nl80211/fake_kernel.h"

namespace rttloc::nl80211 {
namespace {

using core::RangeStatus;
using testing::FakeFactory;
using testing::FakeKernel;
using testing::FtmCapaSpec;
using testing::IeSpec;
using testing::Mac;
using testing::PeerSpec;

constexpr uint32_t kIfindex = 7;
constexpr const char* kAp1 = "02:00:00:00:00:00";
constexpr const char* kAp2 = "02:00:00:00:01:00";

class Nl80211RadioTest : public ::testing::Test {
 protected:
  void SetUpKernel(std::optional<FtmCapaSpec> ftm = FtmCapaSpec{}) {
    kernel_.interfaces = {testing::InterfaceMessage(3, "wlan0", 0, "02:00:00:00:00:00",
                                                    NL80211_CMD_NEW_INTERFACE, NL80211_IFTYPE_AP),
                          testing::InterfaceMessage(kIfindex, "wlan2", 2, "02:00:00:00:02:00")};
    kernel_.wiphy_parts = testing::WiphyDump(0, "phy0", std::nullopt);
    for (const GenlMessage& m : testing::WiphyDump(2, "phy2", ftm))
      kernel_.wiphy_parts.push_back(m);
    IeSpec ht40;
    ht40.ht_secondary = 1;
    kernel_.scan_results = {
        testing::ScanResultMessage(kIfindex, kAp1, 2412, -3000, testing::BuildIes(IeSpec{})),
        testing::ScanResultMessage(kIfindex, kAp2, 2437, -4500, testing::BuildIes(ht40)),
    };
  }
  void Make(Nl80211Options options = {}) {
    radio_ = std::make_unique<Nl80211Radio>(std::make_unique<FakeFactory>(&kernel_), options, now_);
    Events(now_);
  }
  std::vector<core::RadioEvent> Events(double t) {
    now_ = t;
    return radio_->Poll(t);
  }
  core::ScanEvent Scan() {
    EXPECT_TRUE(radio_->StartScan(now_).has_value());
    kernel_.FinishScan(kIfindex);
    auto events = Events(now_ + 0.5);
    EXPECT_EQ(events.size(), 1u);
    return events.empty() ? core::ScanEvent{} : std::get<core::ScanEvent>(events[0]);
  }
  core::RangeRequest Request(std::vector<const char*> bssids, int burst = 2) {
    core::RangeRequest r;
    r.burst_size = burst;
    for (const char* b : bssids) r.targets.push_back({Mac(b), 0, 20, core::RangingMode::kTwoSided});
    return r;
  }
  std::vector<FtmPeerRequest> LastStartPeers() {
    auto starts = kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START);
    if (starts.empty()) return {};
    constexpr AttrRule kTop[] = {
        {NL80211_ATTR_PEER_MEASUREMENTS, AttrKind::kNested, "PEER_MEASUREMENTS", true}};
    auto top = AttrSet::Parse(starts.back().message.attrs, kTop, "start");
    EXPECT_TRUE(top.has_value());
    auto peers = ParsePeerRequests(top->Bytes(NL80211_ATTR_PEER_MEASUREMENTS));
    EXPECT_TRUE(peers.has_value());
    return peers ? *peers : std::vector<FtmPeerRequest>{};
  }

  FakeKernel kernel_;
  std::unique_ptr<Nl80211Radio> radio_;
  double now_ = 100.0;
};

TEST_F(Nl80211RadioTest, FindsTheFtmCapableStationInterfaceAndItsCapability) {
  SetUpKernel();
  Make();
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
  ASSERT_TRUE(radio_->Interface().has_value());
  EXPECT_EQ(radio_->Interface()->name, "wlan2");
  const core::RadioCapabilities caps = radio_->Capabilities();
  EXPECT_EQ(caps.max_peers, 4);
  EXPECT_TRUE(caps.two_sided);
  EXPECT_FALSE(caps.one_sided);
  EXPECT_EQ(caps.bandwidths_mhz, (std::vector<int>{20, 40, 80}));
  auto devices = radio_->Devices();
  ASSERT_EQ(devices.size(), 1u);  // the AP interface is not a device of ours
  EXPECT_EQ(devices[0].ifindex, 7);
  EXPECT_EQ(devices[0].name, "wlan2");
  EXPECT_EQ(devices[0].address.ToString(), "02:00:00:00:02:00");
  EXPECT_EQ(devices[0].wiphy, 2u);
  EXPECT_TRUE(devices[0].ftm_initiator);
  EXPECT_EQ(devices[0].max_peers, 4u);
  EXPECT_EQ(devices[0].ranging_modes, (std::vector<std::string>{"two_sided"}));
  EXPECT_EQ(devices[0].state, core::DeviceState::kIdle);
  // The split dump was asked for.
  auto dumps = kernel_.SentCommands(NL80211_CMD_GET_WIPHY);
  ASSERT_EQ(dumps.size(), 1u);
  EXPECT_EQ(dumps[0].flags & kNlmFDump, kNlmFDump);
}

TEST_F(Nl80211RadioTest, AWiphyWithoutFtmInitiatorIsUnsupportedWithAReasonAndNoBusyLoop) {
  SetUpKernel(std::nullopt);
  Make();
  const core::RadioHealth health = radio_->Health();
  EXPECT_EQ(health.availability, core::RadioAvailability::kUnsupported);
  EXPECT_EQ(health.reason,
            "wlan2 (phy2): the driver offers no FTM initiator (no peer-measurement capability in "
            "the wiphy dump)");
  auto started = radio_->StartRanging(Request({kAp1}), now_);
  ASSERT_FALSE(started.has_value());
  EXPECT_EQ(started.error().code, core::ErrorCode::kUnsupported);
  EXPECT_FALSE(radio_->NextEventTime().has_value());
  EXPECT_EQ(radio_->Devices()[0].state, core::DeviceState::kUnsupported);
  // Scans still work (RSSI for coarse positions).
  EXPECT_EQ(Scan().bss.size(), 2u);
}

TEST_F(Nl80211RadioTest, WithoutAnInterfaceItIsNoDeviceAndFindsOneThatAppears) {
  SetUpKernel();
  auto interfaces = kernel_.interfaces;
  kernel_.interfaces.clear();
  Make();
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kNoDevice);
  EXPECT_EQ(radio_->Health().reason, "no Wi-Fi station interface");
  EXPECT_EQ(radio_->NextEventTime(), now_ + 2.0);
  kernel_.interfaces = interfaces;
  Events(now_ + 1.0);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kNoDevice);
  Events(now_ + 1.0);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
}

TEST_F(Nl80211RadioTest, ScanTriggersWaitsForTheEventThenDumpsAndParses) {
  SetUpKernel();
  Make();
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  ASSERT_EQ(kernel_.SentCommands(NL80211_CMD_TRIGGER_SCAN).size(), 1u);
  EXPECT_TRUE(Events(now_ + 0.1).empty());
  EXPECT_TRUE(kernel_.SentCommands(NL80211_CMD_GET_SCAN).empty());
  EXPECT_EQ(radio_->NextEventTime(), 100.0 + 15.0);  // the scan deadline
  kernel_.FinishScan(kIfindex);
  auto events = Events(now_ + 0.2);
  ASSERT_EQ(events.size(), 1u);
  const auto& scan = std::get<core::ScanEvent>(events[0]);
  EXPECT_DOUBLE_EQ(scan.t_s, 100.3);
  ASSERT_EQ(scan.bss.size(), 2u);
  EXPECT_EQ(scan.bss[0].bssid.ToString(), kAp1);
  EXPECT_EQ(scan.bss[0].ssid, "rttloc-test");
  EXPECT_DOUBLE_EQ(scan.bss[0].signal_dbm, -30.0);
  EXPECT_TRUE(scan.bss[0].ftm_responder);
  EXPECT_EQ(scan.bss[1].bw_mhz, 40);
  EXPECT_EQ(radio_->counters().scans, 1);
}

TEST_F(Nl80211RadioTest, ScanEventsOfAnotherInterfaceAreIgnored) {
  SetUpKernel();
  Make();
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  kernel_.FinishScan(3);
  EXPECT_TRUE(Events(now_ + 0.1).empty());
  EXPECT_TRUE(kernel_.SentCommands(NL80211_CMD_GET_SCAN).empty());
}

TEST_F(Nl80211RadioTest, ABusyScanJoinsTheRunningOneAndAnAbortedScanStillReportsItsResults) {
  SetUpKernel();
  kernel_.trigger_error = -EBUSY;
  Make();
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  EXPECT_TRUE(Events(now_ + 0.1).empty());
  EXPECT_EQ(radio_->counters().scan_busy, 1);
  kernel_.FinishScan(kIfindex, NL80211_CMD_SCAN_ABORTED);
  auto events = Events(now_ + 0.1);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(std::get<core::ScanEvent>(events[0]).bss.size(), 2u);
  EXPECT_EQ(radio_->counters().scans_aborted, 1);
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_TRIGGER_SCAN).size(), 1u);
}

TEST_F(Nl80211RadioTest, AScanWhoseEndIsNeverHeardReadsTheCacheAtItsDeadline) {
  SetUpKernel();
  Make();
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  EXPECT_TRUE(Events(114.0).empty());
  auto events = Events(115.0);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(radio_->LastError(), "scan on wlan2 timed out; reading the cache");
}

TEST_F(Nl80211RadioTest, LostEventsMakeAWaitingScanReadTheCache) {
  SetUpKernel();
  Make();
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  Events(now_ + 0.1);
  kernel_.Channel(ChannelKind::kEvents)->Overrun();
  EXPECT_EQ(Events(now_ + 0.1).size(), 1u);
}

TEST_F(Nl80211RadioTest, StaleCacheEntriesAreNotReportedAsSeen) {
  SetUpKernel();
  AttrWriter w;
  w.PutU32(NL80211_ATTR_IFINDEX, kIfindex);
  const size_t bss = w.BeginNested(NL80211_ATTR_BSS);
  w.PutMac(NL80211_BSS_BSSID, Mac("0a:00:00:00:00:09"));
  w.PutU32(NL80211_BSS_FREQUENCY, 2462);
  w.PutU32(NL80211_BSS_SEEN_MS_AGO, 25000);
  w.EndNested(bss);
  kernel_.scan_results.push_back({NL80211_CMD_NEW_SCAN_RESULTS, w.Take()});
  Make();
  EXPECT_EQ(Scan().bss.size(), 2u);
}

TEST_F(Nl80211RadioTest, RangingSendsTheScannedChannelWaitsForCompleteAndConvertsRtt) {
  SetUpKernel();
  Make();
  Scan();
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1, kAp2}), now_).has_value());
  EXPECT_TRUE(radio_->RangingInFlight());
  auto peers = LastStartPeers();
  ASSERT_EQ(peers.size(), 2u);
  EXPECT_EQ(peers[0].freq_mhz, 2412);
  EXPECT_EQ(peers[0].width, ChanWidth::k20NoHt);
  EXPECT_EQ(peers[0].preamble, Preamble::kLegacy);
  EXPECT_EQ(peers[1].freq_mhz, 2437);
  EXPECT_EQ(peers[1].width, ChanWidth::k40);
  EXPECT_EQ(peers[1].center_freq1_mhz, 2447);
  EXPECT_EQ(peers[1].preamble, Preamble::kHt);
  EXPECT_TRUE(peers[0].asap);
  EXPECT_EQ(peers[0].ftms_per_burst, 2);
  auto start = kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).back();
  EXPECT_EQ(start.kind, ChannelKind::kMeasurement);
  EXPECT_EQ(start.flags & kNlmFAck, kNlmFAck);
  EXPECT_EQ(kernel_.open_sessions, 1);

  PeerSpec p1;
  p1.addr = kAp1;
  p1.rtt_avg_ps = 33356;  // 5.0 m
  p1.host_time_ns = 100'600'000'000;
  kernel_.PmsrResult(1, p1);
  EXPECT_TRUE(Events(100.7).empty());
  PeerSpec p2;
  p2.addr = kAp2;
  p2.rtt_avg_ps.reset();
  p2.dist_avg_mm = 12345;
  p2.host_time_ns = 100'650'000'000;
  kernel_.PmsrResult(1, p2);
  kernel_.PmsrComplete(1);
  auto events = Events(100.8);
  ASSERT_EQ(events.size(), 1u);
  const auto& range = std::get<core::RangeEvent>(events[0]);
  EXPECT_DOUBLE_EQ(range.t_s, 100.65);  // HOST_TIME, not the time we read it
  ASSERT_EQ(range.results.size(), 2u);
  EXPECT_EQ(range.results[0].status, RangeStatus::kSuccess);
  EXPECT_NEAR(range.results[0].dist_m, 5.0, 1e-3);
  EXPECT_NEAR(*range.results[0].dist_sd_m, std::sqrt(400.0) * 1e-12 * 299792458.0 / 2, 1e-9);
  EXPECT_DOUBLE_EQ(*range.results[0].rssi_dbm, -45.0);
  EXPECT_EQ(range.results[0].attempts, 8);
  EXPECT_EQ(range.results[0].freq_mhz, 2412);
  EXPECT_EQ(range.results[0].mode, core::RangingMode::kTwoSided);
  EXPECT_DOUBLE_EQ(range.results[1].dist_m, 12.345);
  EXPECT_EQ(range.results[1].bw_mhz, 40);
  EXPECT_EQ(kernel_.open_sessions, 0);  // the session socket closes after COMPLETE
  EXPECT_FALSE(radio_->RangingInFlight());
}

TEST_F(Nl80211RadioTest, ResultsOfAnotherCookieAreIgnoredAndMissingPeersReportNoResponse) {
  SetUpKernel();
  Make();
  Scan();
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1, kAp2}), now_).has_value());
  PeerSpec p1;
  p1.addr = kAp1;
  kernel_.PmsrResult(99, p1);
  kernel_.PmsrComplete(99);
  EXPECT_TRUE(Events(now_ + 0.1).empty());
  kernel_.PmsrResult(1, p1);
  kernel_.PmsrComplete(1);
  auto events = Events(now_ + 0.1);
  ASSERT_EQ(events.size(), 1u);
  const auto& range = std::get<core::RangeEvent>(events[0]);
  EXPECT_EQ(range.results[0].status, RangeStatus::kSuccess);
  EXPECT_EQ(range.results[1].status, RangeStatus::kNoResponse);
  EXPECT_EQ(range.results[1].reason, "no result for this peer before PEER_MEASUREMENT_COMPLETE");
}

TEST_F(Nl80211RadioTest, AtMostMaxPeersGoInOneRequestAndOneEventAnswersThemAll) {
  FtmCapaSpec spec;
  spec.max_peers = 2;
  SetUpKernel(spec);
  Make();
  Scan();
  core::RangeRequest request = Request({kAp1, kAp2});
  for (const char* b : {"0a:00:00:00:00:01", "0a:00:00:00:00:02", "0a:00:00:00:00:03"}) {
    request.targets.push_back({Mac(b), 5180, 20, core::RangingMode::kTwoSided});
  }
  ASSERT_TRUE(radio_->StartRanging(request, now_).has_value());
  for (uint64_t cookie = 1; cookie <= 3; ++cookie) {
    EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).size(), cookie);
    EXPECT_LE(LastStartPeers().size(), 2u);
    kernel_.PmsrComplete(cookie);
    auto events = Events(now_ + 0.1);
    EXPECT_EQ(events.size(), cookie == 3 ? 1u : 0u);
    if (!events.empty()) {
      EXPECT_EQ(std::get<core::RangeEvent>(events[0]).results.size(), 5u);
    }
  }
  EXPECT_EQ(LastStartPeers()[0].freq_mhz,
            5180);  // unscanned targets: their own frequency at 20 MHz
}

TEST_F(Nl80211RadioTest, ScansAndMeasurementsNeverOverlap) {
  SetUpKernel();
  Make();
  Scan();
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1}), now_).has_value());
  EXPECT_TRUE(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).empty());
  EXPECT_EQ(radio_->Devices()[0].state, core::DeviceState::kIdle);
  kernel_.FinishScan(kIfindex);
  auto events = Events(now_ + 0.1);
  ASSERT_EQ(events.size(), 1u);  // the scan
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).size(), 1u);
  EXPECT_EQ(radio_->Devices()[0].state, core::DeviceState::kRanging);
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_TRIGGER_SCAN).size(),
            2u);  // waits for the measurement
  kernel_.PmsrComplete(1);
  Events(now_ + 0.1);
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_TRIGGER_SCAN).size(), 3u);
  auto busy = radio_->StartRanging(Request({kAp1}), now_);
  ASSERT_TRUE(busy.has_value());
  auto again = radio_->StartRanging(Request({kAp1}), now_);
  ASSERT_FALSE(again.has_value());
  EXPECT_EQ(again.error().code, core::ErrorCode::kBusy);
}

TEST_F(Nl80211RadioTest, ARejectedRequestFailsItsPeersWithTheKernelsExtackText) {
  SetUpKernel();
  kernel_.start_errors = {-EINVAL};
  kernel_.start_extack = "invalid channel definition";
  Make();
  Scan();
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1}), now_).has_value());
  auto events = Events(now_ + 0.1);
  ASSERT_EQ(events.size(), 1u);
  const auto& r = std::get<core::RangeEvent>(events[0]).results.at(0);
  EXPECT_EQ(r.status, RangeStatus::kFailed);
  EXPECT_EQ(r.reason, "PEER_MEASUREMENT_START: Invalid argument (-22): invalid channel definition");
  EXPECT_EQ(radio_->LastError(), r.reason);
  EXPECT_EQ(kernel_.open_sessions, 0);
}

TEST_F(Nl80211RadioTest, EbusyOnStartRetriesWithBackoff) {
  SetUpKernel();
  kernel_.start_errors = {-EBUSY, -EBUSY};
  Make();
  Scan();
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1}), now_).has_value());
  Events(now_);
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).size(), 1u);
  EXPECT_DOUBLE_EQ(*radio_->NextEventTime(), now_ + 0.25);
  Events(now_ + 0.25);
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).size(), 2u);
  EXPECT_DOUBLE_EQ(*radio_->NextEventTime(), now_ + 0.5);
  Events(now_ + 0.5);
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).size(), 3u);
  kernel_.PmsrResult(1, PeerSpec{});
  kernel_.PmsrComplete(1);
  auto events = Events(now_ + 0.1);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(std::get<core::RangeEvent>(events[0]).results[0].status, RangeStatus::kSuccess);
  EXPECT_EQ(radio_->counters().start_busy, 2);
}

TEST_F(Nl80211RadioTest, TheWatchdogAbortsAMeasurementThatNeverCompletesAndTheRadioCarriesOn) {
  SetUpKernel();
  Make();
  Scan();
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1}), now_).has_value());
  const double started = now_;
  EXPECT_DOUBLE_EQ(*radio_->NextEventTime(), started + 1.25 + 1.0);
  EXPECT_TRUE(Events(started + 2.2).empty());
  EXPECT_EQ(kernel_.open_sessions, 1);
  auto events = Events(started + 2.25);
  ASSERT_EQ(events.size(), 1u);
  const auto& r = std::get<core::RangeEvent>(events[0]).results.at(0);
  EXPECT_EQ(r.status, RangeStatus::kFailed);
  EXPECT_EQ(r.reason,
            "measurement timed out: no PEER_MEASUREMENT_COMPLETE 1.0 s after the 1250 ms kernel "
            "timeout; aborted");
  EXPECT_EQ(kernel_.open_sessions, 0);  // closing the socket aborts it in the kernel
  EXPECT_EQ(radio_->counters().measurement_timeouts, 1);
  ASSERT_TRUE(radio_->StartRanging(Request({kAp2}), now_).has_value());
  kernel_.PmsrComplete(2);
  EXPECT_EQ(Events(now_ + 0.1).size(), 1u);
}

TEST_F(Nl80211RadioTest, NoResponseBacksTheBssidOffAndBusyRetryTimeIsHonoured) {
  SetUpKernel();
  Make();
  Scan();
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1, kAp2}), now_).has_value());
  PeerSpec silent;
  silent.addr = kAp1;
  silent.status = NL80211_PMSR_STATUS_FAILURE;
  silent.fail_reason = NL80211_PMSR_FTM_FAILURE_NO_RESPONSE;
  PeerSpec busy;
  busy.addr = kAp2;
  busy.status = NL80211_PMSR_STATUS_FAILURE;
  busy.fail_reason = NL80211_PMSR_FTM_FAILURE_PEER_BUSY;
  busy.busy_retry_s = 3;
  kernel_.PmsrResult(1, silent);
  kernel_.PmsrResult(1, busy);
  kernel_.PmsrComplete(1);
  auto first = std::get<core::RangeEvent>(Events(now_ + 0.1).at(0));
  EXPECT_EQ(first.results[0].status, RangeStatus::kNoResponse);
  EXPECT_EQ(first.results[1].status, RangeStatus::kFailed);
  EXPECT_EQ(first.results[1].reason, "peer_busy (retry in 3 s)");

  // Within both holds: answered at once (the reason is as of the request), nothing sent.
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1, kAp2}), now_).has_value());
  auto held = std::get<core::RangeEvent>(Events(now_ + 1.0).at(0));
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).size(), 1u);
  EXPECT_EQ(held.results[0].status, RangeStatus::kNoResponse);
  EXPECT_EQ(held.results[0].reason, "backed off after no_response (1 time) (retry in 5 s)");
  EXPECT_EQ(held.results[1].reason, "backed off after peer_busy (retry in 3 s)");
  // After the busy hold only the busy peer goes out again.
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1, kAp2}), now_ + 2.0).has_value());
  auto peers = LastStartPeers();
  ASSERT_EQ(peers.size(), 1u);
  EXPECT_EQ(peers[0].addr.ToString(), kAp2);
}

TEST_F(Nl80211RadioTest, OneSidedTargetsAreAnsweredAsUnsupportedAndKeepTheirMode) {
  SetUpKernel();
  Make();
  Scan();
  core::RangeRequest request = Request({kAp1});
  request.targets[0].mode = core::RangingMode::kOneSided;
  ASSERT_TRUE(radio_->StartRanging(request, now_).has_value());
  auto events = Events(now_);
  ASSERT_EQ(events.size(), 1u);
  const auto& r = std::get<core::RangeEvent>(events[0]).results.at(0);
  EXPECT_EQ(r.mode, core::RangingMode::kOneSided);
  EXPECT_EQ(r.status, RangeStatus::kFailed);
  EXPECT_EQ(r.reason,
            "one-sided RTT is not offered by this driver (no upstream nl80211 driver offers it)");
  EXPECT_TRUE(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).empty());
}

TEST_F(Nl80211RadioTest, AnInterfaceThatGoesDownIsNoDeviceUntilItComesBackUp) {
  SetUpKernel();
  Make();
  Scan();
  kernel_.up = false;
  ASSERT_TRUE(radio_->StartRanging(Request({kAp1}), now_).has_value());
  auto events = Events(now_ + 0.1);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(std::get<core::RangeEvent>(events[0]).results[0].reason, "wlan2 is down (ENETDOWN)");
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kNoDevice);
  EXPECT_EQ(radio_->Health().reason, "wlan2 is down (ENETDOWN)");
  EXPECT_EQ(radio_->Devices()[0].state, core::DeviceState::kDown);
  EXPECT_FALSE(radio_->StartRanging(Request({kAp1}), now_).has_value());
  // Re-probed every 2 s; still down: stays so.
  Events(now_ + 2.0);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kNoDevice);
  kernel_.up = true;
  Events(now_ + 2.0);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
  EXPECT_EQ(radio_->Devices()[0].state, core::DeviceState::kIdle);
}

TEST_F(Nl80211RadioTest, ARemovedInterfaceIsNoDeviceAndANewOneIsPickedUp) {
  SetUpKernel();
  Make();
  ASSERT_TRUE(radio_->StartScan(now_).has_value());
  auto interfaces = kernel_.interfaces;
  kernel_.interfaces.resize(1);
  kernel_.Event(testing::InterfaceMessage(kIfindex, "wlan2", 2, "02:00:00:00:02:00",
                                          NL80211_CMD_DEL_INTERFACE));
  Events(now_ + 0.1);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kNoDevice);
  EXPECT_EQ(radio_->Health().reason, "no Wi-Fi station interface");
  kernel_.interfaces = {interfaces[0],
                        testing::InterfaceMessage(9, "wlan3", 2, "02:00:00:00:03:00")};
  kernel_.Event(testing::InterfaceMessage(9, "wlan3", 2, "02:00:00:00:03:00"));
  Events(now_ + 0.1);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
  EXPECT_EQ(radio_->Interface()->name, "wlan3");
}

// The identity learned offsets are kept under: the chosen interface's driver and firmware, read
// once when it is chosen; unknown before, empty when the driver does not say, and then why.
TEST_F(Nl80211RadioTest, TheIdentityIsTheChosenInterfacesDriverAndFirmware) {
  SetUpKernel();
  auto interfaces = kernel_.interfaces;
  kernel_.interfaces.clear();
  kernel_.driver_info = DriverInfo{"iwlwifi", "72.daa05125.0 ty-a0-gf-a0-72.uc"};
  Make();
  EXPECT_EQ(radio_->Identity(), std::nullopt);  // no interface yet
  kernel_.interfaces = interfaces;
  Events(now_ + 2.0);
  ASSERT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
  EXPECT_EQ(radio_->Identity(),
            (core::DeviceIdentity{"iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc", ""}));
  Scan();
  EXPECT_EQ(kernel_.driver_info_reads, 1);  // not on every scan

  kernel_.driver_info.reset();  // a driver that does not answer ETHTOOL_GDRVINFO
  kernel_.interfaces = {interfaces[0],
                        testing::InterfaceMessage(9, "wlan3", 2, "02:00:00:00:03:00")};
  kernel_.Event(testing::InterfaceMessage(kIfindex, "wlan2", 2, "02:00:00:00:02:00",
                                          NL80211_CMD_DEL_INTERFACE));
  kernel_.Event(testing::InterfaceMessage(9, "wlan3", 2, "02:00:00:00:03:00"));
  Events(now_ + 0.1);
  ASSERT_EQ(radio_->Interface()->name, "wlan3");
  EXPECT_EQ(radio_->Identity(), (core::DeviceIdentity{"", "ETHTOOL_GDRVINFO on wlan3: refused"}));
  EXPECT_EQ(kernel_.driver_info_reads, 2);
}

TEST_F(Nl80211RadioTest, AFirmwareVersionThatIsNotTextIsEscaped) {
  SetUpKernel();
  kernel_.driver_info = DriverInfo{"iwlwifi", "72.daa\xff\x01"};
  Make();
  Events(now_ + 2.0);
  ASSERT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
  EXPECT_EQ(radio_->Identity(), (core::DeviceIdentity{"iwlwifi 72.daa\\xff\\x01", ""}));
}

// A Linux interface name may hold any byte but '/', ':' and white space: it is published (D-Bus
// refuses broken UTF-8) and logged escaped, and goes to the ethtool ioctl as the kernel gave it.
TEST_F(Nl80211RadioTest, AnInterfaceNameThatIsNotTextIsShownEscapedAndUsedAsItIs) {
  SetUpKernel(std::nullopt);
  kernel_.interfaces[1] = testing::InterfaceMessage(kIfindex, "wl\xe9n2", 2, "02:00:00:00:02:00");
  kernel_.wiphy_parts = testing::WiphyDump(2, "ph\xffy2", std::nullopt);
  for (const char* configured : {"wl\xe9n2", "wl\\xe9n2"}) {  // Interface= as bytes or as shown
    Nl80211Options options;
    options.interface = configured;
    Make(options);
    ASSERT_TRUE(radio_->Interface().has_value()) << configured;
    EXPECT_EQ(radio_->Interface()->name, "wl\\xe9n2");
    EXPECT_EQ(kernel_.driver_info_name, "wl\xe9n2");
    auto devices = radio_->Devices();
    ASSERT_EQ(devices.size(), 1u);
    EXPECT_EQ(devices[0].name, "wl\\xe9n2");
    EXPECT_EQ(radio_->Health().reason,
              "wl\\xe9n2 (ph\\xffy2): the driver offers no FTM initiator (no peer-measurement "
              "capability in the wiphy dump)");
  }
  Nl80211Options other;
  other.interface = "n\xe9";
  Make(other);
  EXPECT_EQ(radio_->Health().reason, "no Wi-Fi station interface named n\\xe9");
}

TEST_F(Nl80211RadioTest, AFailedDiscoveryKeepsTheReasonTheDeviceWasLostFor) {
  SetUpKernel();
  Make();
  kernel_.dump_error = -ENOBUFS;
  kernel_.Event(testing::InterfaceMessage(kIfindex, "wlan2", 2, "02:00:00:00:02:00",
                                          NL80211_CMD_DEL_INTERFACE));
  Events(now_ + 0.1);
  EXPECT_EQ(radio_->Health().reason, "wlan2 was removed");
  EXPECT_EQ(radio_->LastError(), "GET_INTERFACE: No buffer space available (-105)");
  EXPECT_EQ(radio_->NextEventTime(), now_ + 2.0);  // tried again
  kernel_.dump_error = 0;
  Events(now_ + 2.0);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
}

TEST_F(Nl80211RadioTest, ADiscoveryWhoseAnswerIsLostIsRetried) {
  SetUpKernel();
  kernel_.drop_dumps = true;
  Make();
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kNoDevice);
  EXPECT_EQ(radio_->NextEventTime(), now_ + 10.0);
  kernel_.drop_dumps = false;
  Events(now_ + 10.0);
  EXPECT_EQ(radio_->LastError(), "device discovery got no answer within 10 s");
  EXPECT_EQ(radio_->NextEventTime(), now_ + 2.0);
  Events(now_ + 2.0);
  EXPECT_EQ(radio_->Health().availability, core::RadioAvailability::kAvailable);
  EXPECT_EQ(kernel_.SentCommands(NL80211_CMD_GET_INTERFACE).size(), 2u);
}

TEST_F(Nl80211RadioTest, RawMeasurementsGoOutAsGiven) {
  SetUpKernel();
  Make();
  PmsrStartRequest raw;
  FtmPeerRequest peer;
  peer.addr = Mac(kAp1);
  peer.freq_mhz = 2412;
  peer.width = ChanWidth::k40;  // no centre frequency: the kernel will refuse it
  peer.preamble = Preamble::kHt;
  peer.ftms_per_burst = 4;
  raw.peers = {peer};
  ASSERT_TRUE(radio_->StartRawMeasurement(raw, now_).has_value());
  auto peers = LastStartPeers();
  ASSERT_EQ(peers.size(), 1u);
  EXPECT_EQ(peers[0].width, ChanWidth::k40);
  EXPECT_EQ(peers[0].center_freq1_mhz, 0);
}

}  // namespace
}  // namespace rttloc::nl80211
