// libFuzzer: .npz (zip) parsing, inflate and CRC checks, then the arrays.
#include <cstdint>

#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/io/npz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = (spa::log::set_level(spa::log::Level::Quiet), true);
  (void)quiet;
  try {
    std::vector<std::string> skipped;
    const spa::io::NpzMap m = spa::io::parse_npz(data, size, "fuzz.npz", &skipped);
    for (const auto& [k, a] : m) (void)a.to_vector<float>();
    (void)spa::io::serialize_npz(m, {false, true});
  } catch (const spa::Error&) {
  }
  return 0;
}
