// Writes the seed datagrams of tests/fuzz/corpus/netlink_fuzz (committed; run again after a change
// to the codec's messages): what the kernel sends rttlocd, built with the unit tests' message
// helpers. Usage: netlink_seeds OUT_DIR
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "nl80211/netlink.h"
#include "tests/nl80211/kernel_messages.h"

int main(int argc, char** argv) {
  using namespace rttloc::nl80211;
  using namespace rttloc::nl80211::testing;
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  constexpr uint16_t kFamily = 0x1c;
  auto write = [&](const std::string& name, const Bytes& bytes) {
    std::ofstream(dir + "/" + name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  };
  Bytes dump;
  for (const GenlMessage& part : WiphyDump(0, "phy0", FtmCapaSpec{})) {
    const Bytes one = EncodeData(kFamily, kNlmFMulti, 7, 0, part);
    dump.insert(dump.end(), one.begin(), one.end());
  }
  const Bytes done = EncodeDone(7, 0);
  dump.insert(dump.end(), done.begin(), done.end());
  write("wiphy-dump", dump);
  write("interface", EncodeData(kFamily, 0, 8, 0, InterfaceMessage(3, "wlan0", 0)));
  IeSpec ies;
  ies.vht_width = 1;
  ies.vht_seg0 = 42;
  write("scan-result",
        EncodeData(kFamily, kNlmFMulti, 9, 0,
                   ScanResultMessage(3, "02:00:00:00:00:01", 5180, -6100, BuildIes(ies))));
  write("scan-notice",
        EncodeData(kFamily, 0, 0, 0, ScanNoticeMessage(NL80211_CMD_NEW_SCAN_RESULTS, 3)));
  PeerSpec peer;
  peer.addr = "02:00:00:00:00:01";
  write("pmsr-result", EncodeData(kFamily, 0, 0, 0, testing::PmsrResultMessage(0x1234, peer)));
  PeerSpec failed;
  failed.status = NL80211_PMSR_STATUS_FAILURE;
  failed.fail_reason = 1;
  failed.rtt_avg_ps.reset();
  write("pmsr-failed", EncodeData(kFamily, 0, 0, 0, testing::PmsrResultMessage(0x1234, failed)));
  write("pmsr-complete", EncodeData(kFamily, 0, 0, 0, PmsrCompleteMessage(0x1234)));
  write("error", EncodeError(10, 0, -95, "FTM not supported", 0x1234));
  return 0;
}
