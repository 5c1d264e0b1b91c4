// Internal to src/io: .npy header and dtype parsing shared by npy.cpp, npz.cpp and pickle.cpp.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "spa/io/npy.h"

namespace spa::io {

struct NpyHeader {
  std::string descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
  size_t data_offset = 0;  // first data byte
};

struct DtypeInfo {
  bool valid = false;  // a supported numeric dtype, text (kinds 'U', 'S') or an object dtype ('O')
  char kind = '?';     // 'f', 'i', 'u', 'b', 'U', 'S', 'O'
  size_t size = 0;     // bytes per element
  bool swap = false;   // stored in the non-native byte order
  bool numeric() const { return kind == 'f' || kind == 'i' || kind == 'u' || kind == 'b'; }
};

DtypeInfo dtype_info(const std::string& descr);
NpyHeader parse_npy_header(const uint8_t* bytes, size_t size, const std::string& name);
std::string npy_shape_str(const std::vector<int64_t>& shape);
// Throws spa::Error (naming `name`) unless every dimension is >= 0 and the product of the
// non-zero ones times item_size fits int64, as numpy requires ("array is too big"); a zero
// dimension does not excuse the others (fuzz/regressions/npy/zero-dim-overflow.npy).
void check_npy_shape(const std::vector<int64_t>& shape, size_t item_size, const std::string& name);

// parse_npy, taking over `bytes`: the header is cut off in place and the buffer becomes the
// array's data, so a large member is not copied (npz.cpp; issue #23).
NpyArray parse_npy_owned(ByteBuffer&& bytes, const std::string& name);

}  // namespace spa::io
