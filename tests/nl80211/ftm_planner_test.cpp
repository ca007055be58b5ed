#include "nl80211/ftm_planner.h"

#include <gtest/gtest.h>
#include <linux/nl80211.h>

#include "tests/nl80211/kernel_messages.h"

namespace rttloc::nl80211 {
namespace {

using testing::Mac;

FtmCapabilities Caps(uint32_t bandwidths, uint32_t preambles) {
  FtmCapabilities caps;
  caps.max_peers = 5;
  caps.asap = true;
  caps.non_asap = true;
  caps.bandwidths = bandwidths;
  caps.preambles = preambles;
  return caps;
}
constexpr uint32_t kAllWidths = 0x3f;  // 20_NOHT .. 160
constexpr uint32_t kAllPreambles = (1 << 0) | (1 << 1) | (1 << 2) | (1 << 4);

BssInfo Vht80() {
  BssInfo b;
  b.bss.bssid = Mac("0a:00:00:00:00:01");
  b.bss.freq_mhz = 5200;  // channel 40, the second 20 MHz of 36-48
  b.width = ChanWidth::k80;
  b.center_freq1_mhz = 5210;
  b.ht = b.vht = true;
  return b;
}

TEST(ChooseChannelTest, UsesTheApsOperatingWidthWhenTheInitiatorCan) {
  auto c = ChooseChannel(Vht80(), Caps(kAllWidths, kAllPreambles));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->width, ChanWidth::k80);
  EXPECT_EQ(c->center_freq1_mhz, 5210);
  EXPECT_EQ(c->preamble, Preamble::kVht);
}

TEST(ChooseChannelTest, NarrowsToTheSubChannelHoldingThePrimary) {
  // No 80 MHz: the 40 MHz half containing 5200 is 5180-5220, centred at 5190.
  auto c = ChooseChannel(Vht80(), Caps((1 << 0) | (1 << 1) | (1 << 2), kAllPreambles));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->width, ChanWidth::k40);
  EXPECT_EQ(c->center_freq1_mhz, 5190);
  EXPECT_EQ(c->preamble, Preamble::kVht);
  BssInfo upper = Vht80();
  upper.bss.freq_mhz = 5240;  // channel 48: upper half 5220-5260
  auto d = ChooseChannel(upper, Caps((1 << 0) | (1 << 1) | (1 << 2), kAllPreambles));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->center_freq1_mhz, 5230);
}

TEST(ChooseChannelTest, PicksAPreambleTheWidthAllowsAndFallsBackToLegacy20) {
  // Only LEGACY and HT offered: 80 MHz needs VHT or HE, so 40 MHz with HT.
  auto c = ChooseChannel(Vht80(), Caps(kAllWidths, (1 << 0) | (1 << 1)));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->width, ChanWidth::k40);
  EXPECT_EQ(c->preamble, Preamble::kHt);
  // Only 20_NOHT and LEGACY.
  auto d = ChooseChannel(Vht80(), Caps(1 << 0, 1 << 0));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->width, ChanWidth::k20NoHt);
  EXPECT_EQ(d->center_freq1_mhz, 0);
  EXPECT_EQ(d->preamble, Preamble::kLegacy);
  BssInfo he = Vht80();
  he.he = true;
  auto e = ChooseChannel(he, Caps(kAllWidths, kAllPreambles));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->preamble, Preamble::kHe);
}

TEST(ChooseChannelTest, FailsWhenNoWidthAndPreambleFit) {
  auto c = ChooseChannel(Vht80(), Caps(1 << 3, 1 << 1));  // 80 MHz only, HT only
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().message,
            "no FTM bandwidth and preamble of the initiator fits the AP's 80 MHz channel");
}

TEST(PlanFtmTest, SplitsIntoMaxPeersBatchesAndClampsFtmsPerBurst) {
  FtmCapabilities caps = Caps(kAllWidths, kAllPreambles);
  caps.max_peers = 2;
  caps.max_ftms_per_burst = 3;
  core::RangeRequest request;
  request.burst_size = 8;
  for (int i = 1; i <= 5; ++i) {
    request.targets.push_back({Mac(("0a:00:00:00:00:0" + std::to_string(i)).c_str()), 2412, 20,
                               core::RangingMode::kTwoSided});
  }
  FtmPlan plan = PlanFtm(request, caps, {}, PeerBackoff{}, 0.0);
  ASSERT_EQ(plan.batches.size(), 3u);
  EXPECT_EQ(plan.batches[0].size(), 2u);
  EXPECT_EQ(plan.batches[2].size(), 1u);
  EXPECT_EQ(plan.batches[0][0].request.ftms_per_burst, 3);
  EXPECT_TRUE(plan.batches[0][0].request.asap);
  EXPECT_TRUE(plan.answered.empty());
}

TEST(PlanFtmTest, NonAsapOnlyInitiatorsGetNonAsapRequests) {
  FtmCapabilities caps = Caps(kAllWidths, kAllPreambles);
  caps.asap = false;
  core::RangeRequest request;
  request.targets.push_back({Mac("0a:00:00:00:00:01"), 2412, 20, core::RangingMode::kTwoSided});
  FtmPlan plan = PlanFtm(request, caps, {}, PeerBackoff{}, 0.0);
  ASSERT_EQ(plan.batches.size(), 1u);
  EXPECT_FALSE(plan.batches[0][0].request.asap);
}

TEST(PlanFtmTest, TargetsWithoutAFrequencyOrScanAreAnswered) {
  core::RangeRequest request;
  request.targets.push_back({Mac("0a:00:00:00:00:01"), 0, 20, core::RangingMode::kTwoSided});
  FtmPlan plan = PlanFtm(request, Caps(kAllWidths, kAllPreambles), {}, PeerBackoff{}, 0.0);
  EXPECT_TRUE(plan.batches.empty());
  ASSERT_EQ(plan.answered.size(), 1u);
  EXPECT_EQ(plan.answered[0].reason, "not in the scan results");
}

TEST(PeerBackoffTest, HoldsDoubleUpToTheMaximumAndSuccessClearsThem) {
  PeerBackoff backoff(BackoffOptions{5.0, 12.0, 2});
  const auto ap = Mac("0a:00:00:00:00:01");
  backoff.OnFailure(ap, NL80211_PMSR_FTM_FAILURE_NO_RESPONSE, std::nullopt, 0.0);
  EXPECT_TRUE(backoff.HeldReason(ap, 4.9).has_value());
  EXPECT_FALSE(backoff.HeldReason(ap, 5.0).has_value());
  backoff.OnFailure(ap, NL80211_PMSR_FTM_FAILURE_PEER_NOT_CAPABLE, std::nullopt, 10.0);
  EXPECT_TRUE(backoff.HeldReason(ap, 19.9).has_value());
  EXPECT_FALSE(backoff.HeldReason(ap, 20.0).has_value());
  backoff.OnFailure(ap, std::nullopt, std::nullopt, 30.0);  // a timeout counts too
  EXPECT_EQ(*backoff.HeldReason(ap, 30.0), "backed off after timeout (3 times) (retry in 12 s)");
  EXPECT_EQ(backoff.Failures(ap), 3);
  backoff.OnSuccess(ap);
  EXPECT_FALSE(backoff.HeldReason(ap, 30.0).has_value());
  EXPECT_EQ(backoff.Failures(ap), 0);
}

TEST(PeerBackoffTest, UnspecifiedFailuresBackOffOnlyWhenRepeated) {
  PeerBackoff backoff(BackoffOptions{5.0, 300.0, 2});
  const auto ap = Mac("0a:00:00:00:00:01");
  backoff.OnFailure(ap, NL80211_PMSR_FTM_FAILURE_UNSPECIFIED, std::nullopt, 0.0);
  EXPECT_FALSE(backoff.HeldReason(ap, 0.0).has_value());
  backoff.OnFailure(ap, NL80211_PMSR_FTM_FAILURE_UNSPECIFIED, std::nullopt, 1.0);
  EXPECT_TRUE(backoff.HeldReason(ap, 1.0).has_value());
  backoff.OnFailure(ap, NL80211_PMSR_FTM_FAILURE_INVALID_TIMESTAMP, std::nullopt, 100.0);
  EXPECT_FALSE(backoff.HeldReason(ap, 100.0).has_value());  // a one-off glitch: no hold
}

TEST(ToRangeResultTest, ConvertsEachStatus) {
  PlannedPeer planned;
  planned.target = {Mac("0a:00:00:00:00:01"), 2412, 20, core::RangingMode::kTwoSided};
  PmsrPeerResult peer;
  peer.addr = planned.target.bssid;
  peer.status = NL80211_PMSR_STATUS_SUCCESS;
  peer.rtt_avg_ps = 66713;  // 10.0 m
  auto ok = ToRangeResult(peer, planned, 4);
  EXPECT_EQ(ok.status, core::RangeStatus::kSuccess);
  EXPECT_NEAR(ok.dist_m, 10.0, 1e-3);
  EXPECT_EQ(ok.attempts, 4);
  EXPECT_EQ(ok.successes, 4);
  EXPECT_FALSE(ok.dist_sd_m.has_value());
  peer.rtt_avg_ps.reset();
  auto empty = ToRangeResult(peer, planned, 4);
  EXPECT_EQ(empty.status, core::RangeStatus::kFailed);
  EXPECT_EQ(empty.reason, "success without RTT_AVG or DIST_AVG");
  peer.status = NL80211_PMSR_STATUS_TIMEOUT;
  EXPECT_EQ(ToRangeResult(peer, planned, 4).status, core::RangeStatus::kNoResponse);
  peer.status = NL80211_PMSR_STATUS_FAILURE;
  peer.fail_reason = NL80211_PMSR_FTM_FAILURE_NO_RESPONSE;
  EXPECT_EQ(ToRangeResult(peer, planned, 4).status, core::RangeStatus::kNoResponse);
  peer.fail_reason = NL80211_PMSR_FTM_FAILURE_WRONG_CHANNEL;
  auto wrong = ToRangeResult(peer, planned, 4);
  EXPECT_EQ(wrong.status, core::RangeStatus::kFailed);
  EXPECT_EQ(wrong.reason, "wrong_channel");
  EXPECT_EQ(wrong.successes, 0);
}

TEST(BatchTimeoutTest, GrowsWithPeers) {
  EXPECT_EQ(BatchTimeoutMs(1), 1250u);
  EXPECT_EQ(BatchTimeoutMs(5), 2250u);
}

}  // namespace
}  // namespace rttloc::nl80211
