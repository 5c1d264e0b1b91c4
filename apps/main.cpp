// The full program, spa-cli. The `spa` users run is the small front in front.cpp, which answers
// --version and --help itself and execs this program for every command that does work, with
// OMP_WAIT_POLICY=passive already set. This main sets up the process, converts argv, and leaves
// everything else to run_cli().
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "spa/cli/cli.h"
#include "spa/core/log.h"
#include "spa/core/runtime.h"

int main(int argc, char** argv) {
  // OpenMP reads OMP_WAIT_POLICY once, in libgomp's constructor, before main; passive waiting,
  // because spinning threads made 2-thread runs up to 10x slower on a busy machine (docs/METHOD.md section 13).
  // The front sets it before exec. Run directly without it, re-exec once with it set (this costs
  // a second start of LibTorch; setting it from .preinit_array does not work: glibc's own
  // initialiser resets environ after it, BENCHMARKS.md "Start-up").
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    setenv("OMP_WAIT_POLICY", "passive", 1);
    execv("/proc/self/exe", argv);  // only returns on failure; then carry on without it
  }
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() == 2 && args[0] == "--dump-help") return spa::cli::dump_help(args[1]);  // a build step
  spa::configure_allocator();
  spa::log::set_level(spa::log::Level::Normal);
  return spa::cli::run_cli(args);
}
