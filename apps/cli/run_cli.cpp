#include "spa/cli/cli.h"

#include <unistd.h>

#include <cstdio>
#include <functional>
#include <map>

#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/fs.h"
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
    {"bench", "run a benchmark suite (body, kernels, data, mesh, animate, paper, startup)", verb_bench},
    {"demo", "the whole pipeline on the embedded synthetic default", verb_demo},
    {"view", "serve the web viewer for a .glb on 127.0.0.1 and print the URL", verb_view},
    {"launch", "run N ranks of a verb on this machine (spa launch --nproc 2 -- train ...)", verb_launch},
};

void print_usage() {
  std::printf("spa %s - Semantic-Preserved Point-based Human Avatars\n\n", SPA_VERSION);
  std::printf("usage: spa VERB [options]   (spa VERB --help for a verb's options)\n\nverbs:\n");
  for (const auto& v : kVerbs) std::printf("  %-16s %s\n", v.name, v.summary);
}

// What run_cli(args) prints on stdout (stdout is pointed at a temporary file meanwhile).
std::string captured_stdout(const std::vector<std::string>& args) {
  std::fflush(stdout);
  std::FILE* tmp = std::tmpfile();
  SPA_CHECK(tmp != nullptr, "dump_help: cannot create a temporary file");
  const int saved = dup(1);
  dup2(fileno(tmp), 1);
  run_cli(args);
  std::fflush(stdout);
  dup2(saved, 1);
  close(saved);
  std::string text;
  std::rewind(tmp);
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof(buf), tmp)) > 0;) text.append(buf, n);
  std::fclose(tmp);
  return text;
}

// A C++ string literal of `text`, one source line per line of text.
std::string literal(const std::string& text) {
  std::string out = "\"";
  for (const unsigned char c : text) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c == '\n') {
      out += "\\n\"\n    \"";
    } else if (c < 0x20 || c >= 0x7f) {
      out += fmt::format("\\{:03o}", c);
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

}  // namespace

std::vector<std::string> verb_names() {
  std::vector<std::string> names;
  for (const auto& v : kVerbs) names.emplace_back(v.name);
  return names;
}

int dump_help(const std::string& path) {
  try {
    std::string out = "// Generated at build time by `spa-cli --dump-help` (apps/CMakeLists.txt); do not edit.\n";
    out += "static const char kUsage[] =\n    " + literal(captured_stdout({"--help"})) + ";\n";
    out += "static const char* const kVerbNames[] = {";
    for (const auto& v : kVerbs) out += fmt::format("\"{}\", ", v.name);
    out += "};\nstatic const struct {\n  const char* key;\n  const char* text;\n} kHelp[] = {\n";
    for (const auto& v : kVerbs)
      out += fmt::format("    {{\"{}\",\n     {}}},\n", v.name, literal(captured_stdout({v.name, "--help"})));
    for (const auto& suite : bench_suite_names())
      out += fmt::format("    {{\"bench {}\",\n     {}}},\n", suite, literal(captured_stdout({"bench", suite, "--help"})));
    out += "};\n";
    write_text_atomic(path, out);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "spa-cli --dump-help: error: %s\n", e.what());
    return 1;
  }
}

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
