// The command-line interface as a testable function: main() only converts argv.
#pragma once
#include <string>
#include <vector>

namespace spa::cli {

// args excludes the program name. Returns the process exit code: 0 success, 1 error (a one-line
// message on stderr), 2 usage error or a verb that is not built yet.
int run_cli(const std::vector<std::string>& args);

}  // namespace spa::cli
