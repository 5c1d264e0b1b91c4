// libFuzzer: PLY (ascii and binary) parsing, then both writers on the result.
// The work per input is spa::fuzz::one_ply (fuzz_targets.h), shared with the replay test.
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  spa::fuzz::one_ply(data, size);
  return 0;
}
