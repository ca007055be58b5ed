// Kernel messages: any datagram is decoded into frames or refused, and every nl80211 parser runs on
// every data frame of it; the whole input also goes to the parsers that take a bare attribute nest.
#include <map>

#include "nl80211/codec.h"
#include "nl80211/netlink.h"
#include "tests/fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::nl80211;
  const ByteView bytes(data, size);
  if (auto frames = DecodeDatagram(bytes)) {
    for (const NetlinkFrame& frame : *frames) {
      if (frame.kind != NetlinkFrame::Kind::kData) continue;
      const GenlMessage& message = frame.message;
      std::map<uint32_t, WiphyInfo> wiphys;
      (void)MergeWiphyMessage(message, wiphys);
      (void)ParseInterface(message);
      (void)ParseScanResult(message);
      (void)ParseScanNotice(message);
      (void)ParsePmsrResult(message);
      (void)ParsePmsrComplete(message);
    }
  }
  (void)ParsePmsrCapabilities(bytes);
  (void)ParseIes(bytes, 5180);
  (void)ParsePmsrPeers(bytes);
  (void)ParsePeerRequests(bytes);
  (void)ParseFtmPeerRequest(bytes);
  return 0;
}
