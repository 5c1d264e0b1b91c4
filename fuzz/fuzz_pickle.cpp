// libFuzzer: the pickle VM, then the writer on whatever was decoded.
// The work per input is spa::fuzz::one_pickle (fuzz_targets.h), shared with the replay test.
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  spa::fuzz::one_pickle(data, size);
  return 0;
}
