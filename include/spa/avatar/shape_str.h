// "[2, 300, 3]": tensor shapes in error messages (fmt cannot format c10::IntArrayRef directly).
#pragma once
#include <c10/util/ArrayRef.h>

#include <string>

namespace spa::avatar {

inline std::string shape_str(c10::IntArrayRef s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

}  // namespace spa::avatar
