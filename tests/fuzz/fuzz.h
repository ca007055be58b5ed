// Shared pieces of the fuzz targets (tests/fuzz/README.md): each target defines
// LLVMFuzzerTestOneInput, and a property that does not hold aborts, which libFuzzer and the corpus
// runner both report as a failure with the input that caused it.
#ifndef RTTLOC_TESTS_FUZZ_FUZZ_H_
#define RTTLOC_TESTS_FUZZ_FUZZ_H_

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace rttloc::fuzz {

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

[[noreturn]] inline void Fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz property failed: %s: %s\n", what, detail.c_str());
  std::abort();
}

// A value parsed from the input, written back with `write`, must parse again (`parse`) and write
// the same text: what rttloc writes, it reads back unchanged.
template <typename Value, typename Parse, typename Write>
void ExpectRoundTrip(const char* what, const Value& value, Parse parse, Write write) {
  const std::string written = write(value);
  auto again = parse(written);
  if (!again) Fail(what, again.error().ToString());
  if (write(*again) != written) Fail(what, written);
}

}  // namespace rttloc::fuzz

#endif  // RTTLOC_TESTS_FUZZ_FUZZ_H_
