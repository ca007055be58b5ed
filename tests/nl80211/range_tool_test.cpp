// `rttlocctl range` (nl80211/range_tool.cpp) against the fake kernel: its output and exit codes
// when the kernel refuses for lack of CAP_NET_ADMIN, when no peer is measured, and when one is.
#include "nl80211/range_tool.h"

#include <gtest/gtest.h>
#include <linux/nl80211.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "tests/nl80211/fake_kernel.h"

namespace rttloc::nl80211 {
namespace {

using testing::FakeFactory;
using testing::FakeKernel;
using testing::PeerSpec;

constexpr uint32_t kIfindex = 7;
constexpr const char* kAp1 = "02:00:00:00:00:00";
constexpr const char* kAp2 = "02:00:00:00:01:00";

// One run of the command: exit code, stdout, stderr.
struct CommandRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

class RangeCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    kernel_.interfaces = {testing::InterfaceMessage(kIfindex, "wlan2", 2, "02:00:00:00:02:00")};
    kernel_.wiphy_parts = testing::WiphyDump(2, "phy2", testing::FtmCapaSpec{});
    kernel_.scan_results = {
        testing::ScanResultMessage(kIfindex, kAp1, 2412, -3000, testing::BuildIes({})),
        testing::ScanResultMessage(kIfindex, kAp2, 2437, -4500, testing::BuildIes({})),
    };
    kernel_.finish_scans_on = kIfindex;
  }

  CommandRun Range(std::vector<std::string> bssids) {
    CommandRun run;
    char* out_text = nullptr;
    char* err_text = nullptr;
    size_t out_size = 0, err_size = 0;
    FILE* out = open_memstream(&out_text, &out_size);
    FILE* err = open_memstream(&err_text, &err_size);
    run.exit_code = RangeCommand(std::make_unique<FakeFactory>(&kernel_), "", bssids, 2, out, err);
    std::fclose(out);
    std::fclose(err);
    run.out = out_text;
    run.err = err_text;
    std::free(out_text);
    std::free(err_text);
    return run;
  }

  FakeKernel kernel_;
};

TEST_F(RangeCommandTest, EpermOnTheScanIsOneLineAboutCapNetAdminAndExitCode4) {
  kernel_.trigger_error = -EPERM;  // TRIGGER_SCAN is GENL_UNS_ADMIN_PERM, as START is
  kernel_.start_errors = {-EPERM};
  const CommandRun run = Range({kAp1, kAp2});
  EXPECT_EQ(run.exit_code, kRangeExitNeedsAdmin);
  EXPECT_EQ(run.exit_code, 4);  // documented in docs/daemon.md
  EXPECT_EQ(run.out, "");
  EXPECT_EQ(run.err.rfind("rttlocctl range: needs CAP_NET_ADMIN (run as root)", 0), 0u) << run.err;
  EXPECT_NE(run.err.find("Operation not permitted"), std::string::npos) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
  // It gave up at the scan: nothing was asked to range.
  EXPECT_TRUE(kernel_.SentCommands(NL80211_CMD_PEER_MEASUREMENT_START).empty());
}

TEST_F(RangeCommandTest, EpermOnlyOnTheMeasurementIsTheSameLine) {
  kernel_.start_errors = {-EPERM};
  const CommandRun run = Range({kAp1});
  EXPECT_EQ(run.exit_code, kRangeExitNeedsAdmin);
  EXPECT_EQ(run.err.rfind("rttlocctl range: needs CAP_NET_ADMIN (run as root)", 0), 0u) << run.err;
  EXPECT_NE(run.err.find("PEER_MEASUREMENT_START"), std::string::npos) << run.err;
}

TEST_F(RangeCommandTest, EveryPeerFailingPrintsThemAndExitsWithCode3) {
  kernel_.start_errors = {-EINVAL};
  kernel_.start_extack = "invalid channel definition";
  const CommandRun run = Range({kAp1, kAp2});
  EXPECT_EQ(run.exit_code, kRangeExitAllFailed);
  EXPECT_EQ(run.exit_code, 3);  // documented in docs/daemon.md
  EXPECT_NE(run.out.find(std::string("Peer ") + kAp1 + ": status=failed"), std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find(std::string("Peer ") + kAp2 + ": status=failed"), std::string::npos)
      << run.out;
  EXPECT_EQ(run.err, "rttlocctl range: no peer was measured (2 asked)\n");
}

TEST_F(RangeCommandTest, NoResponseFromEveryPeerIsAlsoCode3) {
  kernel_.on_start = [](FakeKernel& k, uint64_t cookie) {
    for (const char* addr : {kAp1, kAp2}) {
      PeerSpec peer;
      peer.addr = addr;
      peer.status = NL80211_PMSR_STATUS_FAILURE;
      peer.fail_reason = NL80211_PMSR_FTM_FAILURE_NO_RESPONSE;
      k.PmsrResult(cookie, peer);
    }
    k.PmsrComplete(cookie);
  };
  const CommandRun run = Range({kAp1, kAp2});
  EXPECT_EQ(run.exit_code, kRangeExitAllFailed);
  EXPECT_NE(run.out.find("status=no_response"), std::string::npos) << run.out;
}

TEST_F(RangeCommandTest, OnePeerMeasuredIsSuccess) {
  kernel_.on_start = [](FakeKernel& k, uint64_t cookie) {
    PeerSpec ok;
    ok.addr = kAp1;
    k.PmsrResult(cookie, ok);
    PeerSpec silent;
    silent.addr = kAp2;
    silent.status = NL80211_PMSR_STATUS_TIMEOUT;
    k.PmsrResult(cookie, silent);
    k.PmsrComplete(cookie);
  };
  const CommandRun run = Range({kAp1, kAp2});
  EXPECT_EQ(run.exit_code, kRangeExitMeasured);
  EXPECT_EQ(run.err, "");
  EXPECT_NE(run.out.find(std::string("Peer ") + kAp1 + ": status=success"), std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("distance 5.000 m"), std::string::npos) << run.out;
}

TEST_F(RangeCommandTest, ABadBssidIsCode2BeforeAnyKernelTraffic) {
  const CommandRun run = Range({"not-a-mac"});
  EXPECT_EQ(run.exit_code, kRangeExitBadBssid);
  EXPECT_TRUE(kernel_.sent.empty());
}

}  // namespace
}  // namespace rttloc::nl80211
