// Site files: a file that parses writes back (SiteToJson) to one that parses to the same JSON.
#include "core/site.h"
#include "tests/fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::core;
  auto site = ParseSite(rttloc::fuzz::AsText(data, size), "fuzz.site.json");
  if (!site) return 0;
  const std::string written = SiteToJson(*site);
  auto again = ParseSite(written, "written.site.json");
  if (!again) rttloc::fuzz::Fail("a written site parses", again.error().ToString());
  if (SiteToJson(*again) != written) rttloc::fuzz::Fail("a written site round-trips", written);
  return 0;
}
