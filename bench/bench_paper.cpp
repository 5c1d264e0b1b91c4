#include <cstdio>

#include "bench_suites.h"

namespace spa::bench {

int bench_paper(const Args& args) {
  std::fprintf(stderr, "spa bench paper: not built yet (issue #8)\n");
  return 2;
}

}  // namespace spa::bench
