#include "spa/cli/cli_util.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

#include "spa/core/log.h"
#include "spa/dist/process_group.h"
#include "spa/core/runtime.h"

namespace spa::cli {

void add_common_options(CLI::App& app, CommonOptions& o) {
  app.add_option("--threads", o.threads, "CPU threads for LibTorch and kernels (0 = all cores)");
  app.add_flag("--quiet,-q", o.quiet, "Only warnings and errors");
  app.add_flag("--verbose,-v", o.verbose, "Debug output and per-stage timings");
}

void apply_common_options(const CommonOptions& o) {
  log::set_level(o.quiet ? log::Level::Quiet : o.verbose ? log::Level::Verbose : log::Level::Normal);
  configure_runtime({o.threads});
}

std::optional<int> parse_args(CLI::App& app, const std::vector<std::string>& args) {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 consumes from the back
  try {
    app.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s\nRun '%s --help' for usage.\n", app.get_name().c_str(), e.what(),
                 app.get_name().c_str());
    return 2;
  }
  return std::nullopt;
}


void add_dist_options(CLI::App& app, DistOptions& options) {
  app.add_flag("--dist", options.dist,
               "join a data-parallel group from RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT (torchrun's names; RANK + "
               "WORLD_SIZE alone also join) or from Slurm's SLURM_PROCID / SLURM_NTASKS; with SPA_RENDEZVOUS_FILE "
               "(as spa launch sets it) the ranks of this machine meet in that file instead of on MASTER_PORT");
  app.add_option("--dist-timeout", options.timeout_s,
                 "seconds a rank waits for the others in any collective before stopping with an error naming the "
                 "missing rank")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
}

std::shared_ptr<dist::ProcessGroup> join_dist_group(const DistOptions& options, const CommonOptions& common) {
  const auto env = dist::read_dist_env(dist::process_env(), options.dist);
  if (!env) return nullptr;
  auto group = dist::ProcessGroup::join(*env, std::chrono::milliseconds(static_cast<int64_t>(options.timeout_s * 1000)));
  if (!env->rendezvous_file.empty())
    log::info("rank {} of {} ({} variables, rendezvous file {})", group->rank(), group->size(), env->source,
              env->rendezvous_file);
  else
    log::info("rank {} of {} ({} variables, master {}:{})", group->rank(), group->size(), env->source,
              env->master_addr.empty() ? "-" : env->master_addr, env->master_port);
  // One voice: the other ranks print warnings and errors only (launch prefixes their lines).
  if (!group->lead() && !common.verbose) log::set_level(log::Level::Quiet);
  return group;
}

}  // namespace spa::cli
