// libFuzzer: .npy parsing and conversion. Any input must either parse or throw spa::Error.
#include <cstdint>

#include "spa/core/error.h"
#include "spa/io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const spa::io::NpyArray a = spa::io::parse_npy(data, size, "fuzz.npy");
    if (!a.is_object()) {
      const auto v = a.to_vector<double>();
      const auto b = a.to_vector<bool>();
      (void)spa::io::serialize_npy(a);
      (void)v;
      (void)b;
    }
  } catch (const spa::Error&) {
  }
  return 0;
}
