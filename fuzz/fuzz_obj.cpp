// libFuzzer: OBJ parsing (without MTL/texture files: no directory is given).
#include <cstdint>
#include <string>

#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/io/obj.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = (spa::log::set_level(spa::log::Level::Quiet), true);
  (void)quiet;
  try {
    (void)spa::io::parse_obj(std::string(reinterpret_cast<const char*>(data), size), "fuzz.obj");
  } catch (const spa::Error&) {
  }
  return 0;
}
