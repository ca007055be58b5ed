// Site files: a file that parses writes back (SiteToJson) to one that parses to the same JSON.
#include "core/site.h"
#include "tests/fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::core;
  auto site = ParseSite(rttloc::fuzz::AsText(data, size), "fuzz.site.json");
  if (!site) return 0;
  rttloc::fuzz::ExpectRoundTrip(
      "a written site reads back the same", *site,
      [](const std::string& text) { return ParseSite(text, "written.site.json"); }, SiteToJson);
  return 0;
}
