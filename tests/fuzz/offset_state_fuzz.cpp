// rttlocd's state file (learned offsets): a file that parses writes back to one that parses the
// same.
#include "core/offset_state.h"
#include "tests/fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::core;
  auto state = ParseOffsetState(rttloc::fuzz::AsText(data, size), "fuzz-state.json");
  if (!state) return 0;
  const std::string written = OffsetStateToJson(*state);
  auto again = ParseOffsetState(written, "written-state.json");
  if (!again) rttloc::fuzz::Fail("a written state file parses", again.error().ToString());
  if (OffsetStateToJson(*again) != written) {
    rttloc::fuzz::Fail("a written state file round-trips", written);
  }
  return 0;
}
