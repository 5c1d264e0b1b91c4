#include <cstdio>

#include "bench_suites.h"
#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"

namespace spa::cli {
namespace {

struct Suite {
  const char* name;
  int (*run)(const bench::Args&);
};
const Suite kSuites[] = {{"body", bench::bench_body},       {"data", bench::bench_data},
                         {"kernels", bench::bench_kernels}, {"mesh", bench::bench_mesh},
                         {"animate", bench::bench_animate}, {"paper", bench::bench_paper},
                         {"startup", bench::bench_startup},
                         {"dist", bench::bench_dist}};

}  // namespace

std::vector<std::string> bench_suite_names() {
  std::vector<std::string> names;
  for (const auto& s : kSuites) names.emplace_back(s.name);
  return names;
}

int verb_bench(const Args& args) {
  std::string valid;
  for (const auto& s : kSuites) valid += (valid.empty() ? "" : ", ") + std::string(s.name);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::printf("usage: spa bench SUITE [options]   (spa bench SUITE --help)\nsuites:");
    for (const auto& s : kSuites) std::printf(" %s", s.name);
    std::printf("\n");
    return args.empty() ? 2 : 0;
  }
  for (const auto& s : kSuites)
    if (args[0] == s.name) return s.run(Args(args.begin() + 1, args.end()));
  std::fprintf(stderr, "spa bench: unknown suite '%s'; valid: %s\n", args[0].c_str(), valid.c_str());
  return 2;
}

}  // namespace spa::cli
