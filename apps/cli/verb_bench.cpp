#include <cstdio>

#include "bench_suites.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {

int verb_bench(const Args& args) {
  struct Suite {
    const char* name;
    int (*run)(const bench::Args&);
  };
  static const Suite suites[] = {{"body", bench::bench_body},       {"data", bench::bench_data},
                                 {"kernels", bench::bench_kernels}, {"mesh", bench::bench_mesh},
                                 {"animate", bench::bench_animate}, {"paper", bench::bench_paper}};
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: spa bench SUITE [options]   (spa bench SUITE --help)\nsuites:");
    for (const auto& s : suites) std::printf(" %s", s.name);
    std::printf("\n");
    return args.empty() ? 2 : 0;
  }
  for (const auto& s : suites)
    if (args[0] == s.name) return s.run(Args(args.begin() + 1, args.end()));
  std::fprintf(stderr, "spa bench: unknown suite '%s'; valid: body, data, kernels, mesh, animate, paper\n",
               args[0].c_str());
  return 2;
}

}  // namespace spa::cli
