// Thin main: sets up the process, converts argv, and leaves everything else to run_cli().
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "spa/cli/cli.h"
#include "spa/core/log.h"
#include "spa/core/runtime.h"

int main(int argc, char** argv) {
  // OpenMP reads OMP_WAIT_POLICY when the runtime loads, before main: re-exec once with it set,
  // because spinning threads made 2-thread runs up to 10x slower on a busy machine (KERNELS.md).
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    setenv("OMP_WAIT_POLICY", "passive", 1);
    execv("/proc/self/exe", argv);  // only returns on failure; then carry on without it
  }
  spa::configure_allocator();
  spa::log::set_level(spa::log::Level::Normal);
  return spa::cli::run_cli(std::vector<std::string>(argv + 1, argv + argc));
}
