#include <cstdio>

#include "bench_suites.h"

namespace spa::bench {

int bench_kernels(const Args& args) {
  std::fprintf(stderr, "spa bench kernels: not built yet (issue #4)\n");
  return 2;
}

}  // namespace spa::bench
