// libFuzzer: PLY (ascii and binary) parsing, then both writers on the result.
#include <cstdint>

#include "spa/core/error.h"
#include "spa/io/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const spa::Mesh m = spa::io::parse_ply(data, size, "fuzz.ply");
    const std::string b = spa::io::serialize_ply(m, true);
    (void)spa::io::parse_ply(reinterpret_cast<const uint8_t*>(b.data()), b.size(), "roundtrip.ply");
    (void)spa::io::serialize_ply(m, false);
  } catch (const spa::Error&) {
  }
  return 0;
}
