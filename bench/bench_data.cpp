#include <cstdio>

#include "bench_suites.h"

namespace spa::bench {

int bench_data(const Args& args) {
  std::fprintf(stderr, "spa bench data: not built yet (issue #3)\n");
  return 2;
}

}  // namespace spa::bench
