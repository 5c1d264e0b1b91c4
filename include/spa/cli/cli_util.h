// Helpers shared by the verbs: CLI11 parsing with --help handling, and the common options.
#pragma once
#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

namespace spa::cli {

// Options every long-running verb accepts.
struct CommonOptions {
  int threads = 0;  // 0 = all cores
  bool quiet = false;
  bool verbose = false;
};
void add_common_options(CLI::App& app, CommonOptions& options);
// Applies threads and log level (call after a successful parse).
void apply_common_options(const CommonOptions& options);

// Parses args into app. Returns an exit code if the verb should stop now (--help: 0, bad usage:
// 2, with the message printed), or nullopt to continue.
std::optional<int> parse_args(CLI::App& app, const std::vector<std::string>& args);


}  // namespace spa::cli
