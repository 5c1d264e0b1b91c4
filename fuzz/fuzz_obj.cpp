// libFuzzer: OBJ parsing (without MTL/texture files: no directory is given).
// The work per input is spa::fuzz::one_obj (fuzz_targets.h), shared with the replay test.
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  spa::fuzz::one_obj(data, size);
  return 0;
}
