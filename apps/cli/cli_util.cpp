#include "spa/cli/cli_util.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

#include "spa/core/log.h"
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


}  // namespace spa::cli
