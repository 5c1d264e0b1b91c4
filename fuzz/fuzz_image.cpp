// libFuzzer: image decoding (stb_image: PNG, JPEG, BMP, TGA, ...), then the PNG writer.
// The work per input is spa::fuzz::one_image (fuzz_targets.h), shared with the replay test.
#include "fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  spa::fuzz::one_image(data, size);
  return 0;
}
