// libFuzzer: .npy parsing and conversion. Any input must either parse or throw spa::Error.
// The work per input is spa::fuzz::one_npy (fuzz_targets.h), shared with the replay test.
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  spa::fuzz::one_npy(data, size);
  return 0;
}
