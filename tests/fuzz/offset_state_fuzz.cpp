// rttlocd's state file (learned offsets): a file that parses writes back to one that parses the
// same.
#include "core/offset_state.h"
#include "tests/fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rttloc::core;
  auto state = ParseOffsetState(rttloc::fuzz::AsText(data, size), "fuzz-state.json");
  if (!state) return 0;
  rttloc::fuzz::ExpectRoundTrip(
      "a written state file reads back the same", *state,
      [](const std::string& text) { return ParseOffsetState(text, "written-state.json"); },
      OffsetStateToJson);
  return 0;
}
