// rttlocd.conf text: any input gives a validated configuration or an error, never a crash.
#include "daemon/config.h"
#include "tests/fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)rttloc::daemon::ParseConfig(rttloc::fuzz::AsText(data, size), "fuzz.conf");
  return 0;
}
