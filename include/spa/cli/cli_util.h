// Helpers shared by the verbs: CLI11 parsing with --help handling, and the common options.
#pragma once
#include <CLI/CLI.hpp>
#include <memory>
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

// --dist / --dist-timeout, for the verbs that run on several processes (train, eval; issue #17).
struct DistOptions {
  bool dist = false;         // join even without RANK / WORLD_SIZE (Slurm's variables count then)
  double timeout_s = 300;    // every collective's deadline
};
void add_dist_options(CLI::App& app, DistOptions& options);
}  // namespace spa::cli
namespace spa::dist {
class ProcessGroup;
}
namespace spa::cli {
// Joins the group the environment names (nullptr when nothing asks for one) and logs where this
// process sits; ranks other than 0 print warnings and errors only, unless --verbose.
std::shared_ptr<dist::ProcessGroup> join_dist_group(const DistOptions& options, const CommonOptions& common);

}  // namespace spa::cli
