// Large arrays on transparent huge pages where the kernel offers them (THP in madvise mode,
// Debian's default): a 100 MB array then takes 50 page faults instead of 25,000, which were a
// quarter of `spa pose`'s time on the default model (issue #23, BENCHMARKS "Start-up").
#pragma once
#include <cstddef>

namespace spa {

// Blocks of 8 MB and more: 2 MB aligned and advised for huge pages; smaller: operator new.
void* allocate_large(size_t bytes);
void free_large(void* p, size_t bytes) noexcept;
// For memory allocated elsewhere (an Eigen matrix), before it is first written: advises the
// whole 2 MB pages inside [p, p + bytes). A hint; nothing happens where THP is off.
void advise_huge_pages(void* p, size_t bytes) noexcept;

}  // namespace spa
