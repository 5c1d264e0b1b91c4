#include "spa/cli/cli.h"

#include <cstdio>
#include <functional>
#include <map>

#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/log.h"

namespace spa::cli {
namespace {

struct Verb {
  const char* name;
  const char* summary;
  int (*run)(const Args&);
};

const Verb kVerbs[] = {
    {"make-body-model", "write a synthetic SMPL-X-format body model (.npz)", verb_make_body_model},
    {"model-info", "print the layout of an SMPL-X model file", verb_model_info},
    {"pose", "pose a body model with SMPL-X parameters and write the mesh", verb_pose},
    {"make-subject", "write a synthetic scan subject in the X-Humans layout", verb_make_subject},
    {"train", "train an avatar from a subject's scans", verb_train},
    {"animate", "pose an avatar with a motion and write coloured meshes", verb_animate},
    {"compose", "swap body parts between two avatars (virtual try-on)", verb_compose},
    {"eval", "evaluate an avatar against a subject's scans (CD, NC, IoU)", verb_eval},
    {"render", "render meshes, point clouds or avatars to PNG", verb_render},
    {"bench", "run a benchmark suite (body, kernels, data, mesh, animate, paper)", verb_bench},
    {"demo", "the whole pipeline on the embedded synthetic default", verb_demo},
};

void print_usage() {
  std::printf("spa %s - Semantic-Preserved Point-based Human Avatars\n\n", SPA_VERSION);
  std::printf("usage: spa VERB [options]   (spa VERB --help for a verb's options)\n\nverbs:\n");
  for (const auto& v : kVerbs) std::printf("  %-16s %s\n", v.name, v.summary);
}

}  // namespace

int run_cli(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    print_usage();
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "--version") {
    std::printf("spa %s\n", SPA_VERSION);
    return 0;
  }
  for (const auto& v : kVerbs) {
    if (args[0] != v.name) continue;
    try {
      return v.run(Args(args.begin() + 1, args.end()));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "spa %s: error: %s\n", v.name, e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "spa: unknown verb '%s'\n\n", args[0].c_str());
  print_usage();
  return 2;
}

}  // namespace spa::cli
