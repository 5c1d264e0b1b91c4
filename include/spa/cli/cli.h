// The command-line interface as a testable function: main() only converts argv.
#pragma once
#include <string>
#include <vector>

namespace spa::cli {

// args excludes the program name. Returns the process exit code: 0 success, 1 error (a one-line
// message on stderr), 2 usage error or a verb that is not built yet.
int run_cli(const std::vector<std::string>& args);

// Writes `path`, a C++ include file for the front program (apps/front.cpp): the usage text, the
// verb names, and what `spa VERB --help` and `spa bench SUITE --help` print, captured from
// run_cli itself at build time so that the front never drifts from the verbs' parsers.
// Returns 0, or 1 with a message on stderr.
int dump_help(const std::string& path);

}  // namespace spa::cli
