// Content hashes for identifying files and models (not cryptographic).
#pragma once
#include <cstddef>
#include <string>

namespace spa {

// FNV-1a 64 of the bytes, as 16 lowercase hex digits.
std::string fnv1a_hex(const void* data, size_t size);

}  // namespace spa
