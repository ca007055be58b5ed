#include "nl80211/codec.h"

#include <gtest/gtest.h>
#include <linux/nl80211.h>

#include <map>

#include "tests/nl80211/kernel_messages.h"

namespace rttloc::nl80211 {
namespace {

using testing::BuildIes;
using testing::FtmCapaSpec;
using testing::IeSpec;
using testing::PeerSpec;

// Every strict prefix of a message's attributes must parse or fail cleanly (ASan checks reads);
// returns how many prefixes failed.
template <typename Parse>
int FailingPrefixes(const GenlMessage& message, Parse parse) {
  int failures = 0;
  for (size_t n = 0; n < message.attrs.size(); ++n) {
    GenlMessage cut{message.cmd,
                    Bytes(message.attrs.begin(), message.attrs.begin() + static_cast<long>(n))};
    if (!parse(cut).has_value()) ++failures;
  }
  return failures;
}

TEST(WiphyCodecTest, MergesASplitDumpIntoOneWiphyWithItsFtmCapability) {
  FtmCapaSpec spec;
  spec.max_peers = 5;
  spec.max_ftms_per_burst = 31;
  spec.trigger_based = true;
  std::map<uint32_t, WiphyInfo> wiphys;
  for (const GenlMessage& part : testing::WiphyDump(2, "phy2", spec)) {
    ASSERT_TRUE(MergeWiphyMessage(part, wiphys).has_value());
  }
  ASSERT_EQ(wiphys.size(), 1u);
  const WiphyInfo& w = wiphys.at(2);
  EXPECT_EQ(w.name, "phy2");
  EXPECT_TRUE(w.pmsr);
  ASSERT_TRUE(w.ftm.has_value());
  EXPECT_EQ(w.ftm->max_peers, 5u);
  EXPECT_TRUE(w.ftm->asap);
  EXPECT_TRUE(w.ftm->non_asap);
  EXPECT_TRUE(w.ftm->randomize_mac);
  EXPECT_TRUE(w.ftm->trigger_based);
  EXPECT_FALSE(w.ftm->non_trigger_based);
  EXPECT_TRUE(w.ftm->HasPreamble(Preamble::kHe));
  EXPECT_FALSE(w.ftm->HasPreamble(Preamble::kDmg));
  EXPECT_EQ(w.ftm->BandwidthNames(), (std::vector<std::string>{"20-noht", "20", "40", "80"}));
  EXPECT_FALSE(w.ftm->max_bursts_exponent.has_value());
  EXPECT_EQ(w.ftm->max_ftms_per_burst, 31u);
  EXPECT_FALSE(w.ftm->one_sided);
  EXPECT_TRUE(w.HasExtFeature(32));  // byte 4 bit 0: ENABLE_FTM_RESPONDER
  EXPECT_FALSE(w.HasExtFeature(33));
}

TEST(WiphyCodecTest, AWiphyWithoutPeerMeasurementHasNoFtmInitiator) {
  std::map<uint32_t, WiphyInfo> wiphys;
  for (const GenlMessage& part : testing::WiphyDump(0, "phy0", std::nullopt, {})) {
    ASSERT_TRUE(MergeWiphyMessage(part, wiphys).has_value());
  }
  EXPECT_FALSE(wiphys.at(0).pmsr);
  EXPECT_FALSE(wiphys.at(0).ftm.has_value());
  EXPECT_FALSE(wiphys.at(0).HasExtFeature(NL80211_EXT_FEATURE_ENABLE_FTM_RESPONDER));
}

TEST(WiphyCodecTest, PeerMeasurementWithoutFtmTypeIsNotAnInitiator) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_WIPHY, 1);
  const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
  w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, 2);
  const size_t types = w.BeginNested(NL80211_PMSR_ATTR_TYPE_CAPA);
  w.EndNested(types);
  w.EndNested(pmsr);
  std::map<uint32_t, WiphyInfo> wiphys;
  ASSERT_TRUE(MergeWiphyMessage({NL80211_CMD_NEW_WIPHY, w.Take()}, wiphys).has_value());
  EXPECT_TRUE(wiphys.at(1).pmsr);
  EXPECT_FALSE(wiphys.at(1).ftm.has_value());
}

TEST(WiphyCodecTest, RejectsMissingWrongTypeAndDuplicatedCapabilityAttributes) {
  auto parse = [](auto build) {
    AttrWriter w;
    w.PutU32(NL80211_ATTR_WIPHY, 1);
    const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
    build(w);
    w.EndNested(pmsr);
    std::map<uint32_t, WiphyInfo> wiphys;
    auto r = MergeWiphyMessage({NL80211_CMD_NEW_WIPHY, w.Take()}, wiphys);
    return r.has_value() ? std::string("ok") : r.error().message;
  };
  auto ftm_capa = [](AttrWriter& w, bool preambles, bool bw_as_u8, bool dup) {
    const size_t types = w.BeginNested(NL80211_PMSR_ATTR_TYPE_CAPA);
    const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
    if (preambles) w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES, 3);
    if (dup) w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES, 3);
    if (bw_as_u8) {
      w.PutU8(NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS, 3);
    } else {
      w.PutU32(NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS, 3);
    }
    w.EndNested(ftm);
    w.EndNested(types);
  };
  EXPECT_EQ(
      parse([&](AttrWriter& w) { ftm_capa(w, true, false, false); }),
      "wiphy 1: NL80211_ATTR_PEER_MEASUREMENTS: missing attribute NL80211_PMSR_ATTR_MAX_PEERS");
  EXPECT_EQ(parse([&](AttrWriter& w) {
              w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, 4);
              ftm_capa(w, false, false, false);
            }),
            "wiphy 1: NL80211_PMSR_TYPE_FTM capability: missing attribute "
            "NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES");
  EXPECT_EQ(parse([&](AttrWriter& w) {
              w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, 4);
              ftm_capa(w, true, true, false);
            }),
            "wiphy 1: NL80211_PMSR_TYPE_FTM capability: NL80211_PMSR_FTM_CAPA_ATTR_BANDWIDTHS: u32 "
            "with 1 bytes "
            "(want 4)");
  EXPECT_EQ(parse([&](AttrWriter& w) {
              w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, 4);
              ftm_capa(w, true, false, true);
            }),
            "wiphy 1: NL80211_PMSR_TYPE_FTM capability: NL80211_PMSR_FTM_CAPA_ATTR_PREAMBLES: "
            "duplicate attribute");
  EXPECT_EQ(
      parse([&](AttrWriter& w) {
        w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, 4);
        w.PutU32(NL80211_PMSR_ATTR_MAX_PEERS, 4);
      }),
      "wiphy 1: NL80211_ATTR_PEER_MEASUREMENTS: NL80211_PMSR_ATTR_MAX_PEERS: duplicate attribute");
}

TEST(WiphyCodecTest, TruncatedWiphyMessagesNeverReadOutOfBounds) {
  const GenlMessage part = testing::WiphyDump(3, "phy3", FtmCapaSpec{}).back();
  const int failures = FailingPrefixes(part, [](const GenlMessage& m) {
    std::map<uint32_t, WiphyInfo> wiphys;
    return MergeWiphyMessage(m, wiphys);
  });
  EXPECT_GT(failures, static_cast<int>(part.attrs.size()) / 2);
}

TEST(WiphyCodecTest, RejectsAnotherCommand) {
  std::map<uint32_t, WiphyInfo> wiphys;
  auto r = MergeWiphyMessage(testing::InterfaceMessage(3, "wlan0", 0), wiphys);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().message, "wiphy dump: unexpected command NEW_INTERFACE");
}

TEST(InterfaceCodecTest, ParsesNameWiphyAddressAndType) {
  auto info = ParseInterface(testing::InterfaceMessage(7, "wlan2", 2, "42:00:00:00:02:00"));
  ASSERT_TRUE(info.has_value()) << info.error().ToString();
  EXPECT_EQ(info->ifindex, 7u);
  EXPECT_EQ(info->name, "wlan2");
  EXPECT_EQ(info->wiphy, 2u);
  EXPECT_EQ(info->address.ToString(), "42:00:00:00:02:00");
  EXPECT_EQ(info->iftype, static_cast<uint32_t>(NL80211_IFTYPE_STATION));
  EXPECT_EQ(info->wdev, 0x200000001ull);
}

TEST(InterfaceCodecTest, ANameThatIsNotTextIsEscapedAndItsBytesKept) {
  auto info = ParseInterface(testing::InterfaceMessage(7, "wl\xe9n\x01", 2, "42:00:00:00:02:00"));
  ASSERT_TRUE(info.has_value()) << info.error().ToString();
  EXPECT_EQ(info->name, "wl\\xe9n\\x01");
  EXPECT_EQ(info->kernel_name, "wl\xe9n\x01");
  std::map<uint32_t, WiphyInfo> wiphys;
  for (const GenlMessage& m : testing::WiphyDump(2, "ph\xffy2", std::nullopt)) {
    ASSERT_TRUE(MergeWiphyMessage(m, wiphys).has_value());
  }
  EXPECT_EQ(wiphys[2].name, "ph\\xffy2");
}

TEST(InterfaceCodecTest, RejectsMissingIfindexAndShortMac) {
  AttrWriter w;
  w.PutString(NL80211_ATTR_IFNAME, "wlan0");
  w.PutU32(NL80211_ATTR_WIPHY, 0);
  auto a = ParseInterface({NL80211_CMD_NEW_INTERFACE, w.Take()});
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().message, "NEW_INTERFACE interface: missing attribute NL80211_ATTR_IFINDEX");
  AttrWriter m;
  m.PutU32(NL80211_ATTR_IFINDEX, 3);
  m.PutU32(NL80211_ATTR_WIPHY, 0);
  m.PutU32(NL80211_ATTR_MAC, 0);
  auto b = ParseInterface({NL80211_CMD_NEW_INTERFACE, m.Take()});
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().message,
            "NEW_INTERFACE interface: NL80211_ATTR_MAC: MAC address with 4 bytes (want 6)");
}

// An SSID is any 32 octets: what is not text reaches the replay writer, the state file and D-Bus
// escaped, for nlohmann::json and sd-bus refuse broken UTF-8.
TEST(ScanCodecTest, AnSsidThatIsNotTextIsEscapedAsIwPrintsIt) {
  EXPECT_EQ(EscapeText("rttloc-test"), "rttloc-test");
  EXPECT_EQ(EscapeText("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x93\xb6"),
            "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x93\xb6");  // UTF-8 stays
  EXPECT_EQ(EscapeText("caf\xe9"), "caf\\xe9");            // Latin-1
  EXPECT_EQ(EscapeText(std::string("a\0b\n\x7f\\", 6)), "a\\x00b\\x0a\\x7f\\x5c");
  EXPECT_EQ(EscapeText("\xc0\xaf"), "\\xc0\\xaf");                    // overlong '/'
  EXPECT_EQ(EscapeText("\xed\xa0\x80"), "\\xed\\xa0\\x80");           // a surrogate
  EXPECT_EQ(EscapeText("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // above U+10FFFF
  EXPECT_EQ(EscapeText("\xe2\x82"), "\\xe2\\x82");                    // cut short

  IeSpec spec;
  spec.ssid = "Caf\xe9";
  auto bss = ParseScanResult(
      testing::ScanResultMessage(4, "02:00:00:00:00:00", 2412, -3000, BuildIes(spec)));
  ASSERT_TRUE(bss.has_value()) << bss.error().ToString();
  EXPECT_EQ(bss->bss.ssid, "Caf\\xe9");
}

TEST(InterfaceCodecTest, TruncationsFailOrParse) {
  const GenlMessage m = testing::InterfaceMessage(7, "wlan2", 2);
  EXPECT_GT(FailingPrefixes(m, [](const GenlMessage& x) { return ParseInterface(x); }), 0);
}

TEST(ScanCodecTest, ParsesAHostapdBeaconAsHwsimReportsIt) {
  const Bytes ies = BuildIes(IeSpec{});
  auto bss = ParseScanResult(testing::ScanResultMessage(4, "02:00:00:00:00:00", 2412, -3000, ies));
  ASSERT_TRUE(bss.has_value()) << bss.error().ToString();
  EXPECT_EQ(bss->ifindex, 4u);
  EXPECT_EQ(bss->bss.bssid.ToString(), "02:00:00:00:00:00");
  EXPECT_EQ(bss->bss.freq_mhz, 2412);
  EXPECT_DOUBLE_EQ(bss->bss.signal_dbm, -30.0);
  EXPECT_EQ(bss->bss.ssid, "rttloc-test");
  EXPECT_TRUE(bss->bss.ftm_responder);
  EXPECT_EQ(bss->bss.bw_mhz, 20);
  EXPECT_EQ(bss->width, ChanWidth::k20NoHt);
  EXPECT_EQ(bss->last_seen_boottime_ns, 9'325'000'000ull);
  EXPECT_EQ(bss->seen_ms_ago, 40u);
}

TEST(ScanCodecTest, DerivesWidthAndCentreFrequencyFromHtAndVhtOperation) {
  IeSpec ht40;
  ht40.ht_secondary = 3;  // secondary below
  auto a = ParseScanResult(
      testing::ScanResultMessage(1, "0a:00:00:00:00:01", 2437, -5000, BuildIes(ht40)));
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->width, ChanWidth::k40);
  EXPECT_EQ(a->center_freq1_mhz, 2427);
  EXPECT_EQ(a->bss.bw_mhz, 40);

  IeSpec vht80;
  vht80.ht_secondary = 1;
  vht80.vht_width = 1;
  vht80.vht_seg0 = 42;  // 5210 MHz: channels 36-48
  auto b = ParseScanResult(
      testing::ScanResultMessage(1, "0a:00:00:00:00:02", 5180, -6000, BuildIes(vht80)));
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->width, ChanWidth::k80);
  EXPECT_EQ(b->center_freq1_mhz, 5210);
  EXPECT_TRUE(b->vht);

  IeSpec vht160 = vht80;
  vht160.vht_seg1 = 50;  // 160 MHz centred on channel 50
  auto c = ParseScanResult(
      testing::ScanResultMessage(1, "0a:00:00:00:00:03", 5180, -6000, BuildIes(vht160)));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->width, ChanWidth::k160);
  EXPECT_EQ(c->center_freq1_mhz, 5250);

  IeSpec ht20;
  ht20.ht_secondary = 0;
  auto d = ParseScanResult(
      testing::ScanResultMessage(1, "0a:00:00:00:00:04", 5180, -6000, BuildIes(ht20)));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->width, ChanWidth::k20);
  EXPECT_EQ(d->center_freq1_mhz, 0);
}

TEST(ScanCodecTest, ReadsRmEnabledCapabilitiesAndTheAbsentFtmBit) {
  IeSpec spec;
  spec.ftm_responder = false;
  spec.rm_ftm_range_report = true;
  auto bss = ParseScanResult(
      testing::ScanResultMessage(1, "0a:00:00:00:00:05", 2412, -4000, BuildIes(spec)));
  ASSERT_TRUE(bss.has_value());
  EXPECT_FALSE(bss->bss.ftm_responder);
  EXPECT_TRUE(bss->ftm_range_report);
}

TEST(ScanCodecTest, RejectsATruncatedElement) {
  Bytes ies = BuildIes(IeSpec{});
  ies.push_back(61);
  ies.push_back(22);
  ies.push_back(1);
  auto bss = ParseScanResult(testing::ScanResultMessage(1, "0a:00:00:00:00:06", 2412, -4000, ies));
  ASSERT_FALSE(bss.has_value());
  EXPECT_EQ(bss.error().message,
            "NEW_SCAN_RESULTS scan result 0a:00:00:00:00:06: IEs: element 61 at offset 31 is "
            "truncated (length 22)");
}

TEST(ScanCodecTest, RejectsMissingDuplicatedAndOversizedBssAttributes) {
  auto build = [](auto fill) {
    AttrWriter w;
    w.PutU32(NL80211_ATTR_IFINDEX, 1);
    const size_t bss = w.BeginNested(NL80211_ATTR_BSS);
    fill(w);
    w.EndNested(bss);
    auto r = ParseScanResult({NL80211_CMD_NEW_SCAN_RESULTS, w.Take()});
    return r.has_value() ? std::string("ok") : r.error().message;
  };
  const auto bssid = testing::Mac("0a:00:00:00:00:07");
  EXPECT_EQ(build([](AttrWriter& w) { w.PutU32(NL80211_BSS_FREQUENCY, 2412); }),
            "NEW_SCAN_RESULTS scan result NL80211_ATTR_BSS: missing attribute NL80211_BSS_BSSID");
  EXPECT_EQ(
      build([&](AttrWriter& w) {
        w.PutMac(NL80211_BSS_BSSID, bssid);
        w.PutU32(NL80211_BSS_FREQUENCY, 2412);
        w.PutU32(NL80211_BSS_FREQUENCY, 2417);
      }),
      "NEW_SCAN_RESULTS scan result NL80211_ATTR_BSS: NL80211_BSS_FREQUENCY: duplicate attribute");
  EXPECT_EQ(build([&](AttrWriter& w) {
              w.PutMac(NL80211_BSS_BSSID, bssid);
              w.PutU32(NL80211_BSS_FREQUENCY, 2412);
              w.PutS64(NL80211_BSS_SIGNAL_MBM, -3000);
            }),
            "NEW_SCAN_RESULTS scan result NL80211_ATTR_BSS: NL80211_BSS_SIGNAL_MBM: s32 with 8 "
            "bytes (want 4)");
  EXPECT_EQ(build([&](AttrWriter& w) {
              w.PutMac(NL80211_BSS_BSSID, bssid);
              w.PutU32(NL80211_BSS_FREQUENCY, 2412);
            }),
            "ok");
  AttrWriter no_bss;
  no_bss.PutU32(NL80211_ATTR_IFINDEX, 1);
  auto r = ParseScanResult({NL80211_CMD_NEW_SCAN_RESULTS, no_bss.Take()});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().message, "NEW_SCAN_RESULTS scan result: missing attribute NL80211_ATTR_BSS");
}

TEST(ScanCodecTest, TruncatedScanResultsNeverReadOutOfBounds) {
  const GenlMessage m =
      testing::ScanResultMessage(1, "0a:00:00:00:00:08", 2412, -4000, BuildIes(IeSpec{}));
  const int failures = FailingPrefixes(m, [](const GenlMessage& x) { return ParseScanResult(x); });
  EXPECT_GT(failures, static_cast<int>(m.attrs.size()) * 9 / 10);
}

TEST(ScanCodecTest, ParsesScanEventsOfEachKind) {
  for (uint8_t cmd : {uint8_t{NL80211_CMD_TRIGGER_SCAN}, uint8_t{NL80211_CMD_NEW_SCAN_RESULTS},
                      uint8_t{NL80211_CMD_SCAN_ABORTED}}) {
    auto n = ParseScanNotice(testing::ScanNoticeMessage(cmd, 5, 1));
    ASSERT_TRUE(n.has_value());
    EXPECT_EQ(n->cmd, cmd);
    EXPECT_EQ(n->ifindex, 5u);
    EXPECT_EQ(n->wiphy, 1u);
  }
  AttrWriter w;
  w.PutU64(NL80211_ATTR_IFINDEX, 5);
  auto bad = ParseScanNotice({NL80211_CMD_SCAN_ABORTED, w.Take()});
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().message,
            "SCAN_ABORTED event: NL80211_ATTR_IFINDEX: u32 with 8 bytes (want 4)");
}

TEST(PmsrCodecTest, ParsesASuccessfulResultWithRttOnly) {
  PeerSpec spec;
  auto m = ParsePmsrResult(testing::PmsrResultMessage(2, spec));
  ASSERT_TRUE(m.has_value()) << m.error().ToString();
  EXPECT_EQ(m->cookie, 2u);
  EXPECT_EQ(m->wdev, 0x200000001ull);
  ASSERT_EQ(m->peers.size(), 1u);
  const PmsrPeerResult& p = m->peers[0];
  EXPECT_EQ(p.addr.ToString(), "02:00:00:00:00:00");
  EXPECT_EQ(p.status, static_cast<uint32_t>(NL80211_PMSR_STATUS_SUCCESS));
  EXPECT_EQ(p.host_time_ns, 12'000'000'000ull);
  EXPECT_TRUE(p.final);
  EXPECT_TRUE(p.has_ftm);
  EXPECT_EQ(p.rtt_avg_ps, 33356);
  EXPECT_EQ(p.rtt_variance_ps2, 400u);
  EXPECT_FALSE(p.dist_avg_mm.has_value());
  EXPECT_EQ(p.rssi_avg_half_dbm, -90);
  EXPECT_EQ(p.attempts, 8u);
  EXPECT_EQ(p.successes, 8u);
  EXPECT_EQ(p.burst_duration, 15);
  EXPECT_EQ(p.ftms_per_burst, 2);
  EXPECT_EQ(p.burst_index, 0u);
}

TEST(PmsrCodecTest, ParsesFailureReasonAndBusyRetryTime) {
  PeerSpec spec;
  spec.status = NL80211_PMSR_STATUS_FAILURE;
  spec.fail_reason = NL80211_PMSR_FTM_FAILURE_PEER_BUSY;
  spec.busy_retry_s = 7;
  auto m = ParsePmsrResult(testing::PmsrResultMessage(9, spec));
  ASSERT_TRUE(m.has_value());
  const PmsrPeerResult& p = m->peers[0];
  EXPECT_EQ(p.status, static_cast<uint32_t>(NL80211_PMSR_STATUS_FAILURE));
  EXPECT_EQ(p.fail_reason, static_cast<uint32_t>(NL80211_PMSR_FTM_FAILURE_PEER_BUSY));
  EXPECT_EQ(p.busy_retry_s, 7u);
  EXPECT_FALSE(p.rtt_avg_ps.has_value());
  EXPECT_STREQ(FtmFailureName(*p.fail_reason), "peer_busy");
}

TEST(PmsrCodecTest, ParsesDistanceAndNegativeRssi) {
  PeerSpec spec;
  spec.dist_avg_mm = 5000;
  spec.rssi_avg_half_dbm = -121;
  auto m = ParsePmsrResult(testing::PmsrResultMessage(3, spec));
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->peers[0].dist_avg_mm, 5000);
  EXPECT_EQ(m->peers[0].rssi_avg_half_dbm, -121);
}

TEST(PmsrCodecTest, RejectsMissingCookieDuplicateStatusAndShortRtt) {
  AttrWriter no_cookie;
  no_cookie.PutU32(NL80211_ATTR_WIPHY, 2);
  auto a = ParsePmsrResult({NL80211_CMD_PEER_MEASUREMENT_RESULT, no_cookie.Take()});
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().message, "PEER_MEASUREMENT_RESULT: missing attribute NL80211_ATTR_COOKIE");

  AttrWriter dup_cookie;
  dup_cookie.PutU64(NL80211_ATTR_COOKIE, 1);
  dup_cookie.PutU64(NL80211_ATTR_COOKIE, 2);
  auto b = ParsePmsrResult({NL80211_CMD_PEER_MEASUREMENT_RESULT, dup_cookie.Take()});
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().message, "PEER_MEASUREMENT_RESULT: NL80211_ATTR_COOKIE: duplicate attribute");

  auto peer_message = [](auto fill_resp) {
    AttrWriter w;
    w.PutU64(NL80211_ATTR_COOKIE, 1);
    const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
    const size_t peers = w.BeginNested(NL80211_PMSR_ATTR_PEERS);
    const size_t item = w.BeginNested(1);
    w.PutMac(NL80211_PMSR_PEER_ATTR_ADDR, testing::Mac("02:00:00:00:00:00"));
    const size_t resp = w.BeginNested(NL80211_PMSR_PEER_ATTR_RESP);
    fill_resp(w);
    w.EndNested(resp);
    w.EndNested(item);
    w.EndNested(peers);
    w.EndNested(pmsr);
    auto r = ParsePmsrResult({NL80211_CMD_PEER_MEASUREMENT_RESULT, w.Take()});
    return r.has_value() ? std::string("ok") : r.error().message;
  };
  EXPECT_EQ(peer_message([](AttrWriter& w) {
              w.PutU32(NL80211_PMSR_RESP_ATTR_STATUS, 0);
              w.PutU32(NL80211_PMSR_RESP_ATTR_STATUS, 0);
            }),
            "PMSR peer 02:00:00:00:00:00 NL80211_PMSR_PEER_ATTR_RESP: "
            "NL80211_PMSR_RESP_ATTR_STATUS: duplicate "
            "attribute");
  EXPECT_EQ(peer_message([](AttrWriter& w) { w.PutFlag(NL80211_PMSR_RESP_ATTR_FINAL); }),
            "PMSR peer 02:00:00:00:00:00 NL80211_PMSR_PEER_ATTR_RESP: missing attribute "
            "NL80211_PMSR_RESP_ATTR_STATUS");
  EXPECT_EQ(peer_message([](AttrWriter& w) {
              w.PutU32(NL80211_PMSR_RESP_ATTR_STATUS, 0);
              const size_t data = w.BeginNested(NL80211_PMSR_RESP_ATTR_DATA);
              const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
              w.PutU32(NL80211_PMSR_FTM_RESP_ATTR_RTT_AVG, 33356);
              w.EndNested(ftm);
              w.EndNested(data);
            }),
            "PMSR peer 02:00:00:00:00:00 FTM response: NL80211_PMSR_FTM_RESP_ATTR_RTT_AVG: s64 "
            "with 4 bytes (want 8)");
  EXPECT_EQ(peer_message([](AttrWriter& w) { w.PutU32(NL80211_PMSR_RESP_ATTR_STATUS, 2); }), "ok");
}

TEST(PmsrCodecTest, TruncatedResultsNeverReadOutOfBounds) {
  const GenlMessage m = testing::PmsrResultMessage(4, PeerSpec{});
  const int failures = FailingPrefixes(m, [](const GenlMessage& x) { return ParsePmsrResult(x); });
  EXPECT_EQ(failures,
            static_cast<int>(m.attrs.size()));  // the peers nest comes last and is required
}

TEST(PmsrCodecTest, ParsesCompleteAndRejectsItWithoutCookie) {
  auto c = ParsePmsrComplete(testing::PmsrCompleteMessage(77));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->cookie, 77u);
  EXPECT_EQ(c->wiphy, 2u);
  AttrWriter w;
  w.PutU32(NL80211_ATTR_WIPHY, 2);
  auto bad = ParsePmsrComplete({NL80211_CMD_PEER_MEASUREMENT_COMPLETE, w.Take()});
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().message,
            "PEER_MEASUREMENT_COMPLETE: missing attribute NL80211_ATTR_COOKIE");
}

TEST(PmsrStartTest, BuildsTheNestingTheKernelPolicyExpects) {
  PmsrStartRequest request;
  request.ifindex = 6;
  request.timeout_ms = 1500;
  FtmPeerRequest peer;
  peer.addr = testing::Mac("0a:00:00:00:00:02");
  peer.freq_mhz = 5180;
  peer.width = ChanWidth::k80;
  peer.center_freq1_mhz = 5210;
  peer.preamble = Preamble::kVht;
  peer.asap = true;
  peer.ftms_per_burst = 4;
  peer.get_ap_tsf = true;
  request.peers = {peer, peer};
  request.peers[1].addr = testing::Mac("0a:00:00:00:00:03");
  request.peers[1].asap = false;
  const GenlMessage m = BuildPmsrStart(request);
  EXPECT_EQ(m.cmd, NL80211_CMD_PEER_MEASUREMENT_START);

  constexpr AttrRule kTop[] = {
      {NL80211_ATTR_IFINDEX, AttrKind::kU32, "IFINDEX", true},
      {NL80211_ATTR_TIMEOUT, AttrKind::kU32, "TIMEOUT", true},
      {NL80211_ATTR_PEER_MEASUREMENTS, AttrKind::kNested, "PEER_MEASUREMENTS", true},
  };
  auto top = AttrSet::Parse(m.attrs, kTop, "start");
  ASSERT_TRUE(top.has_value());
  EXPECT_EQ(top->U32(NL80211_ATTR_IFINDEX), 6u);
  EXPECT_EQ(top->U32(NL80211_ATTR_TIMEOUT), 1500u);
  auto peers = ParsePeerRequests(top->Bytes(NL80211_ATTR_PEER_MEASUREMENTS));
  ASSERT_TRUE(peers.has_value()) << peers.error().ToString();
  ASSERT_EQ(peers->size(), 2u);
  EXPECT_EQ((*peers)[0].addr.ToString(), "0a:00:00:00:00:02");
  EXPECT_EQ((*peers)[0].freq_mhz, 5180);
  EXPECT_EQ((*peers)[0].width, ChanWidth::k80);
  EXPECT_EQ((*peers)[0].center_freq1_mhz, 5210);
  EXPECT_EQ((*peers)[0].preamble, Preamble::kVht);
  EXPECT_TRUE((*peers)[0].asap);
  EXPECT_EQ((*peers)[0].ftms_per_burst, 4);
  EXPECT_TRUE((*peers)[0].get_ap_tsf);  // found beside DATA: inside it the parser would fail
  EXPECT_FALSE((*peers)[1].asap);
}

TEST(PmsrStartTest, FtmAttributesUseThePolicySizes) {
  PmsrStartRequest request;
  request.ifindex = 1;
  FtmPeerRequest peer;
  peer.addr = testing::Mac("0a:00:00:00:00:02");
  peer.freq_mhz = 2412;
  peer.ftms_per_burst = 2;
  peer.burst_period_100ms = 3;
  request.peers = {peer};
  const Bytes bytes = BuildPmsrStart(request).attrs;
  // FTMS_PER_BURST (6) as u8: nla_len 5; BURST_PERIOD (4) as u16: nla_len 6.
  auto find = [&](uint16_t type, uint16_t len) {
    for (size_t i = 0; i + 4 <= bytes.size(); ++i) {
      if (bytes[i] == len && bytes[i + 1] == 0 && bytes[i + 2] == type && bytes[i + 3] == 0)
        return true;
    }
    return false;
  };
  EXPECT_TRUE(find(NL80211_PMSR_FTM_REQ_ATTR_FTMS_PER_BURST, 5));
  EXPECT_TRUE(find(NL80211_PMSR_FTM_REQ_ATTR_BURST_PERIOD, 6));
  EXPECT_TRUE(find(NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE, 8));
}

TEST(ScanRequestTest, ActiveScanCarriesOneWildcardSsid) {
  const GenlMessage m = BuildTriggerScan(4, {2412, 2437}, true);
  EXPECT_EQ(m.cmd, NL80211_CMD_TRIGGER_SCAN);
  constexpr AttrRule kRules[] = {
      {NL80211_ATTR_IFINDEX, AttrKind::kU32, "IFINDEX", true},
      {NL80211_ATTR_SCAN_SSIDS, AttrKind::kNested, "SSIDS", true},
      {NL80211_ATTR_SCAN_FREQUENCIES, AttrKind::kNested, "FREQS", true},
  };
  auto set = AttrSet::Parse(m.attrs, kRules, "scan");
  ASSERT_TRUE(set.has_value());
  auto ssids = SplitAttrs(set->Bytes(NL80211_ATTR_SCAN_SSIDS), "ssids");
  ASSERT_TRUE(ssids.has_value());
  ASSERT_EQ(ssids->size(), 1u);
  EXPECT_TRUE((*ssids)[0].payload.empty());
  auto freqs = SplitAttrs(set->Bytes(NL80211_ATTR_SCAN_FREQUENCIES), "freqs");
  ASSERT_TRUE(freqs.has_value());
  ASSERT_EQ(freqs->size(), 2u);
  EXPECT_EQ(ReadLe((*freqs)[1].payload), 2437u);
  const GenlMessage passive = BuildTriggerScan(4, {}, false);
  auto p = AttrSet::Parse(passive.attrs, kRules, "scan");
  ASSERT_FALSE(p.has_value());
  EXPECT_EQ(p.error().message, "scan: missing attribute SSIDS");
}

// The rest of the malformed-message matrix: each parser rejects a duplicated, an oversized, an
// undersized (wrong type) and a missing attribute with a message naming it, and survives every
// truncation.
std::string Error(const core::Result<void>& r) { return r.has_value() ? "ok" : r.error().message; }
template <typename T>
std::string Error(const core::Result<T>& r) {
  return r.has_value() ? "ok" : r.error().message;
}

TEST(MalformedMatrixTest, Interface) {
  auto parse = [](auto fill) {
    AttrWriter w;
    fill(w);
    return Error(ParseInterface({NL80211_CMD_NEW_INTERFACE, w.Take()}));
  };
  EXPECT_EQ(parse([](AttrWriter& w) {
              w.PutU32(NL80211_ATTR_IFINDEX, 3);
              w.PutU32(NL80211_ATTR_IFINDEX, 4);
              w.PutU32(NL80211_ATTR_WIPHY, 0);
            }),
            "NEW_INTERFACE interface: NL80211_ATTR_IFINDEX: duplicate attribute");
  EXPECT_EQ(parse([](AttrWriter& w) {
              w.PutU64(NL80211_ATTR_IFINDEX, 3);
              w.PutU32(NL80211_ATTR_WIPHY, 0);
            }),
            "NEW_INTERFACE interface: NL80211_ATTR_IFINDEX: u32 with 8 bytes (want 4)");
  EXPECT_EQ(parse([](AttrWriter& w) {
              w.PutU32(NL80211_ATTR_IFINDEX, 3);
              w.PutU16(NL80211_ATTR_WIPHY, 0);
            }),
            "NEW_INTERFACE interface: NL80211_ATTR_WIPHY: u32 with 2 bytes (want 4)");
  EXPECT_EQ(parse([](AttrWriter& w) { w.PutU32(NL80211_ATTR_IFINDEX, 3); }),
            "NEW_INTERFACE interface: missing attribute NL80211_ATTR_WIPHY");
  EXPECT_EQ(parse([](AttrWriter& w) {
              w.PutU32(NL80211_ATTR_IFINDEX, 3);
              w.PutU32(NL80211_ATTR_WIPHY, 0);
              w.PutString(NL80211_ATTR_IFNAME, "a-name-longer-than-ifnamsiz");
            }),
            "NEW_INTERFACE interface: NL80211_ATTR_IFNAME: 28 bytes (at most 16)");
}

TEST(MalformedMatrixTest, WiphyOversizedMaxPeers) {
  AttrWriter w;
  w.PutU32(NL80211_ATTR_WIPHY, 1);
  const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
  w.PutU64(NL80211_PMSR_ATTR_MAX_PEERS, 4);
  w.EndNested(pmsr);
  std::map<uint32_t, WiphyInfo> wiphys;
  EXPECT_EQ(Error(MergeWiphyMessage({NL80211_CMD_NEW_WIPHY, w.Take()}, wiphys)),
            "wiphy 1: NL80211_ATTR_PEER_MEASUREMENTS: NL80211_PMSR_ATTR_MAX_PEERS: u32 with 8 "
            "bytes (want 4)");
  AttrWriter no_index;
  no_index.PutString(NL80211_ATTR_WIPHY_NAME, "phy0");
  EXPECT_EQ(Error(MergeWiphyMessage({NL80211_CMD_NEW_WIPHY, no_index.Take()}, wiphys)),
            "NEW_WIPHY wiphy: missing attribute NL80211_ATTR_WIPHY");
}

TEST(MalformedMatrixTest, ScanNotice) {
  AttrWriter dup;
  dup.PutU32(NL80211_ATTR_IFINDEX, 5);
  dup.PutU32(NL80211_ATTR_IFINDEX, 6);
  EXPECT_EQ(Error(ParseScanNotice({NL80211_CMD_NEW_SCAN_RESULTS, dup.Take()})),
            "NEW_SCAN_RESULTS event: NL80211_ATTR_IFINDEX: duplicate attribute");
  AttrWriter small;
  small.PutU32(NL80211_ATTR_WDEV, 1);
  EXPECT_EQ(Error(ParseScanNotice({NL80211_CMD_NEW_SCAN_RESULTS, small.Take()})),
            "NEW_SCAN_RESULTS event: NL80211_ATTR_WDEV: u64 with 4 bytes (want 8)");
  // Every attribute of a scan event is optional (a wdev-only device has no ifindex): none missing.
  EXPECT_EQ(Error(ParseScanNotice({NL80211_CMD_NEW_SCAN_RESULTS, {}})), "ok");
  const GenlMessage m = testing::ScanNoticeMessage(NL80211_CMD_SCAN_ABORTED, 5, 1);
  EXPECT_GT(FailingPrefixes(m, [](const GenlMessage& x) { return ParseScanNotice(x); }), 0);
}

TEST(MalformedMatrixTest, PmsrComplete) {
  AttrWriter dup;
  dup.PutU64(NL80211_ATTR_COOKIE, 1);
  dup.PutU64(NL80211_ATTR_COOKIE, 1);
  EXPECT_EQ(Error(ParsePmsrComplete({NL80211_CMD_PEER_MEASUREMENT_COMPLETE, dup.Take()})),
            "PEER_MEASUREMENT_COMPLETE: NL80211_ATTR_COOKIE: duplicate attribute");
  AttrWriter small;
  small.PutU32(NL80211_ATTR_COOKIE, 1);
  EXPECT_EQ(Error(ParsePmsrComplete({NL80211_CMD_PEER_MEASUREMENT_COMPLETE, small.Take()})),
            "PEER_MEASUREMENT_COMPLETE: NL80211_ATTR_COOKIE: u64 with 4 bytes (want 8)");
  AttrWriter big;
  const uint8_t twelve[12] = {};
  big.Put(NL80211_ATTR_COOKIE, twelve);
  EXPECT_EQ(Error(ParsePmsrComplete({NL80211_CMD_PEER_MEASUREMENT_COMPLETE, big.Take()})),
            "PEER_MEASUREMENT_COMPLETE: NL80211_ATTR_COOKIE: u64 with 12 bytes (want 8)");
  const GenlMessage m = testing::PmsrCompleteMessage(5);
  EXPECT_GT(FailingPrefixes(m, [](const GenlMessage& x) { return ParsePmsrComplete(x); }), 0);
  EXPECT_EQ(Error(ParsePmsrComplete(testing::PmsrResultMessage(5, PeerSpec{}))),
            "PMSR complete: unexpected command PEER_MEASUREMENT_RESULT");
}

TEST(MalformedMatrixTest, PmsrResultOversizedStatusAndMissingPeerAddress) {
  auto peer_message = [](auto fill_peer) {
    AttrWriter w;
    w.PutU64(NL80211_ATTR_COOKIE, 1);
    const size_t pmsr = w.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
    const size_t peers = w.BeginNested(NL80211_PMSR_ATTR_PEERS);
    const size_t item = w.BeginNested(1);
    fill_peer(w);
    w.EndNested(item);
    w.EndNested(peers);
    w.EndNested(pmsr);
    return Error(ParsePmsrResult({NL80211_CMD_PEER_MEASUREMENT_RESULT, w.Take()}));
  };
  EXPECT_EQ(peer_message([](AttrWriter& w) {
              w.PutMac(NL80211_PMSR_PEER_ATTR_ADDR, testing::Mac("02:00:00:00:00:00"));
              const size_t resp = w.BeginNested(NL80211_PMSR_PEER_ATTR_RESP);
              w.PutU64(NL80211_PMSR_RESP_ATTR_STATUS, 0);
              w.EndNested(resp);
            }),
            "PMSR peer 02:00:00:00:00:00 NL80211_PMSR_PEER_ATTR_RESP: "
            "NL80211_PMSR_RESP_ATTR_STATUS: u32 with 8 "
            "bytes (want 4)");
  EXPECT_EQ(peer_message([](AttrWriter& w) {
              const size_t resp = w.BeginNested(NL80211_PMSR_PEER_ATTR_RESP);
              w.PutU32(NL80211_PMSR_RESP_ATTR_STATUS, 0);
              w.EndNested(resp);
            }),
            "PMSR peer: missing attribute NL80211_PMSR_PEER_ATTR_ADDR");
  AttrWriter no_peers;
  no_peers.PutU64(NL80211_ATTR_COOKIE, 1);
  const size_t pmsr = no_peers.BeginNested(NL80211_ATTR_PEER_MEASUREMENTS);
  no_peers.EndNested(pmsr);
  EXPECT_EQ(Error(ParsePmsrResult({NL80211_CMD_PEER_MEASUREMENT_RESULT, no_peers.Take()})),
            "PEER_MEASUREMENT_RESULT peers: missing attribute NL80211_PMSR_ATTR_PEERS");
}

TEST(MalformedMatrixTest, PeerRequests) {
  PmsrStartRequest request;
  request.ifindex = 1;
  FtmPeerRequest peer;
  peer.addr = testing::Mac("0a:00:00:00:00:02");
  peer.freq_mhz = 2412;
  peer.ftms_per_burst = 2;
  request.peers = {peer};
  AttrWriter good;
  WritePeerMeasurements(request, good);
  auto nest = SplitAttrs(good.bytes(), "t");
  ASSERT_TRUE(nest.has_value());
  const ByteView inner = (*nest)[0].payload;
  EXPECT_EQ(Error(ParsePeerRequests(inner)), "ok");
  for (size_t n = 0; n < inner.size(); ++n)
    (void)ParsePeerRequests(inner.first(n));  // ASan: no overreads

  auto peer_nest = [](auto fill) {
    AttrWriter w;
    const size_t peers = w.BeginNested(NL80211_PMSR_ATTR_PEERS);
    const size_t item = w.BeginNested(1);
    fill(w);
    w.EndNested(item);
    w.EndNested(peers);
    return Error(ParsePeerRequests(w.bytes()));
  };
  auto chan_and_req = [](AttrWriter& w, bool dup_preamble) {
    const size_t chan = w.BeginNested(NL80211_PMSR_PEER_ATTR_CHAN);
    w.PutU32(NL80211_ATTR_WIPHY_FREQ, 2412);
    w.EndNested(chan);
    const size_t req = w.BeginNested(NL80211_PMSR_PEER_ATTR_REQ);
    const size_t data = w.BeginNested(NL80211_PMSR_REQ_ATTR_DATA);
    const size_t ftm = w.BeginNested(NL80211_PMSR_TYPE_FTM);
    w.PutU32(NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE, 1);
    if (dup_preamble) w.PutU32(NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE, 1);
    w.EndNested(ftm);
    w.EndNested(data);
    w.EndNested(req);
  };
  EXPECT_EQ(peer_nest([&](AttrWriter& w) { chan_and_req(w, false); }),
            "PMSR peer request: missing attribute NL80211_PMSR_PEER_ATTR_ADDR");
  EXPECT_EQ(peer_nest([&](AttrWriter& w) {
              w.PutMac(NL80211_PMSR_PEER_ATTR_ADDR, testing::Mac("0a:00:00:00:00:02"));
              chan_and_req(w, true);
            }),
            "PMSR peer request NL80211_PMSR_TYPE_FTM: NL80211_PMSR_FTM_REQ_ATTR_PREAMBLE: "
            "duplicate attribute");
}

}  // namespace
}  // namespace rttloc::nl80211
