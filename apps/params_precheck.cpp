#include "params_precheck.h"

#include <cstdio>
#include <cstring>
#include <string>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/io/pickle.h"

namespace spa::front {

int precheck_params(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "pose") != 0) return 0;
  std::string path;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--params") == 0 && i + 1 < argc) path = argv[i + 1];
    else if (std::strncmp(argv[i], "--params=", 9) == 0) path = argv[i] + 9;
  }
  const fs::path p(path);
  std::error_code ec;
  if (path.empty() || !fs::is_regular_file(p, ec)) return 0;  // spa-cli reports missing files
  const std::string ext = p.extension().string();
  if (ext != ".pkl" && ext != ".pickle") return 0;
  try {
    io::read_pickle(p);
  } catch (const Error& e) {
    std::fprintf(stderr, "spa pose: error: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace spa::front
