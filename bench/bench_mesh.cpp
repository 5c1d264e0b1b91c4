#include <cstdio>

#include "bench_suites.h"

namespace spa::bench {

int bench_mesh(const Args& args) {
  std::fprintf(stderr, "spa bench mesh: not built yet (issue #7)\n");
  return 2;
}

}  // namespace spa::bench
