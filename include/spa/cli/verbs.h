// One function per CLI verb; each parses its own arguments (args exclude the verb name) and
// returns an exit code. Implemented in apps/cli/verb_<name>.cpp.
#pragma once
#include <string>
#include <vector>

namespace spa::cli {

using Args = std::vector<std::string>;

int verb_make_body_model(const Args& args);
int verb_model_info(const Args& args);
int verb_pose(const Args& args);
int verb_make_subject(const Args& args);
int verb_train(const Args& args);
int verb_animate(const Args& args);
int verb_compose(const Args& args);
int verb_eval(const Args& args);
int verb_render(const Args& args);
int verb_bench(const Args& args);
int verb_demo(const Args& args);
int verb_view(const Args& args);
int verb_launch(const Args& args);

// The verbs and the bench suites by name, in the order `spa --help` / `spa bench --help` list them.
std::vector<std::string> verb_names();
std::vector<std::string> bench_suite_names();

}  // namespace spa::cli
