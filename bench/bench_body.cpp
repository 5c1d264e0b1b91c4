#include <cstdio>

#include "bench_suites.h"

namespace spa::bench {

int bench_body(const Args& args) {
  std::fprintf(stderr, "spa bench body: not built yet (issue #2)\n");
  return 2;
}

}  // namespace spa::bench
