#include <cstdio>

#include "bench_suites.h"

namespace spa::bench {

int bench_animate(const Args& args) {
  std::fprintf(stderr, "spa bench animate: not built yet (issue #6)\n");
  return 2;
}

}  // namespace spa::bench
