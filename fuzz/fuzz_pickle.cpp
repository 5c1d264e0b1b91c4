// libFuzzer: the pickle VM, then the writer on whatever was decoded.
#include <cstdint>

#include "spa/core/error.h"
#include "spa/io/pickle.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    // Two out-of-band buffers so NEXT_BUFFER paths are reachable.
    static const std::vector<std::vector<uint8_t>> buffers = {{1, 2, 3, 4, 5, 6, 7, 8}, {}};
    spa::io::PickleReadOptions opt;
    opt.buffers = &buffers;
    const spa::io::PyValue v = spa::io::parse_pickle(data, size, "fuzz.pkl", opt);
    const auto bytes = spa::io::serialize_pickle(v);
    (void)spa::io::parse_pickle(bytes, "roundtrip.pkl");
  } catch (const spa::Error&) {
  }
  return 0;
}
