// NumPy .npy arrays: parse and write the format numpy.save produces (header versions 1, 2 and 3,
// little- and big-endian, C and Fortran order) for the dtypes model and data files use:
// f4 f8 i1 i2 i4 i8 u1 u2 u4 u8 b1. Object arrays ("|O", pickled payloads) are recognised but
// not decoded (npz readers skip them). No LibTorch here; see npy_torch.h for tensors.
// Budget (read_budget.h, kNpyBudget): 1 x input + 1 MiB: the element data must be exactly the
// bytes after the header, checked before the copy; time linear in the input.
#pragma once
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "spa/core/huge_pages.h"

namespace spa::io {

namespace fs = std::filesystem;

// An allocator whose resize() leaves new bytes uninitialised. Array bytes are always written in
// full right after (inflated, read, converted), so the zero fill of std::allocator would be one
// more pass over every array: 27 % of `spa model-info` before this (issue #23).
template <class T>
struct UninitAllocator : std::allocator<T> {
  // Large arrays on huge pages (core/huge_pages.h).
  T* allocate(size_t n) { return static_cast<T*>(allocate_large(n * sizeof(T))); }
  void deallocate(T* p, size_t n) noexcept { free_large(p, n * sizeof(T)); }
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;  // default-, not value-initialised
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
using ByteBuffer = std::vector<uint8_t, UninitAllocator<uint8_t>>;

struct NpyArray {
  std::string descr;            // numpy dtype string, e.g. "<f4", ">i8", "|u1", "|b1"
  std::vector<int64_t> shape;   // empty for a 0-d (scalar) array
  bool fortran_order = false;   // data is column-major (numpy's order='F')
  ByteBuffer data;              // raw element bytes, numel() * item_size(), in `descr` byte order

  int64_t numel() const;        // product of shape (1 for a 0-d array)
  size_t item_size() const;     // bytes per element, from descr
  char kind() const;            // 'f', 'i', 'u', 'b'; 'U' / 'S' for text, 'O' for object arrays
  bool is_object() const { return kind() == 'O'; }
  bool is_text() const { return kind() == 'U' || kind() == 'S'; }  // e.g. AMASS's gender
  std::vector<std::string> to_strings() const;  // text arrays only, NUL padding removed
  std::string shape_str() const;  // "(3, 4)" as numpy prints it

  // All elements in C (row-major) order, converted to T (float, double, int32_t, int64_t,
  // uint8_t, uint32_t, uint64_t, bool). Byte order and Fortran order are handled here; each
  // element is converted with static_cast, as numpy's astype(T) does (bool: value != 0).
  template <class T>
  std::vector<T> to_vector() const;
};
template <>
std::vector<bool> NpyArray::to_vector<bool>() const;

// An array of `shape` copied from `data` (C order, native little-endian), for T in
// float, double, int32_t, int64_t, uint8_t, uint32_t, uint64_t, bool.
template <class T>
NpyArray make_npy(const std::vector<int64_t>& shape, const T* data);

// Parses the bytes of a .npy file; `name` (path or "file.npz:member") is used in error messages.
// Throws spa::Error for a bad magic, malformed header, unsupported dtype or a size mismatch.
// Object arrays are returned with descr "|O" and the pickled payload in `data`.
NpyArray parse_npy(const std::vector<uint8_t>& bytes, const std::string& name);
NpyArray parse_npy(const uint8_t* bytes, size_t size, const std::string& name);

// The .npy file bytes for `a` (header version 1, or 2 when the header needs it). Throws if the
// dtype is unsupported or data.size() != numel() * item_size().
std::vector<uint8_t> serialize_npy(const NpyArray& a);

NpyArray read_npy(const fs::path& path);
void write_npy(const fs::path& path, const NpyArray& a);  // atomic

// Throws spa::Error unless descr is one of the supported numeric dtypes.
void check_npy_dtype(const std::string& descr, const std::string& name);

}  // namespace spa::io
