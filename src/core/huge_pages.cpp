#include "spa/core/huge_pages.h"

#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

namespace spa {
namespace {
constexpr size_t kHugePage = size_t{2} << 20, kLarge = size_t{8} << 20;
}

void* allocate_large(size_t bytes) {
  if (bytes < kLarge) return ::operator new(bytes);
  const size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  void* p = std::aligned_alloc(kHugePage, rounded);
  if (!p) throw std::bad_alloc();
  ::madvise(p, rounded, MADV_HUGEPAGE);
  return p;
}

void free_large(void* p, size_t bytes) noexcept {
  if (bytes < kLarge)
    ::operator delete(p);
  else
    std::free(p);
}

void advise_huge_pages(void* p, size_t bytes) noexcept {
  if (bytes < kLarge) return;
  const auto begin = (reinterpret_cast<uintptr_t>(p) + kHugePage - 1) / kHugePage * kHugePage;
  const auto end = (reinterpret_cast<uintptr_t>(p) + bytes) / kHugePage * kHugePage;
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

}  // namespace spa
