// libFuzzer: .npz (zip) parsing, inflate and CRC checks, then the arrays.
// The work per input is spa::fuzz::one_npz (fuzz_targets.h), shared with the replay test.
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  spa::fuzz::one_npz(data, size);
  return 0;
}
