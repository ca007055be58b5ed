// Kernel messages: any datagram is decoded into frames or refused, and every nl80211 parser runs on
// every data frame of it; the whole input also goes to the parsers that take a bare attribute nest.
// An SSID, interface or wiphy name that parses is text that JSON (recordings) and D-Bus take.
#include <map>
#include <nlohmann/json.hpp>

#include "nl80211/codec.h"
#include "nl80211/netlink.h"
#include "tests/fuzz/fuzz.h"

namespace {

void ExpectUtf8(const std::string& text) {
  try {
    (void)nlohmann::json(text).dump();
  } catch (const nlohmann::json::exception& e) {
    rttloc::fuzz::Fail("kernel text (an SSID, interface or wiphy name) is UTF-8", e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::nl80211;
  const ByteView bytes(data, size);
  if (auto frames = DecodeDatagram(bytes)) {
    for (const NetlinkFrame& frame : *frames) {
      if (frame.kind != NetlinkFrame::Kind::kData) continue;
      const GenlMessage& message = frame.message;
      std::map<uint32_t, WiphyInfo> wiphys;
      if (MergeWiphyMessage(message, wiphys)) {
        for (const auto& [index, wiphy] : wiphys) ExpectUtf8(wiphy.name);
      }
      if (auto iface = ParseInterface(message)) ExpectUtf8(iface->name);
      if (auto bss = ParseScanResult(message)) ExpectUtf8(bss->bss.ssid);
      (void)ParseScanNotice(message);
      (void)ParsePmsrResult(message);
      (void)ParsePmsrComplete(message);
    }
  }
  (void)ParsePmsrCapabilities(bytes);
  if (auto ies = ParseIes(bytes, 5180)) ExpectUtf8(ies->ssid);
  (void)ParsePmsrPeers(bytes);
  (void)ParsePeerRequests(bytes);
  (void)ParseFtmPeerRequest(bytes);
  return 0;
}
