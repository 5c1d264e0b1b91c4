// Finds and loads libspa_open3d.so on first use (spa/mesh/open3d_plugin.h).
#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>

#include "spa/core/error.h"
#include "spa/core/fs.h"
#include "spa/mesh/open3d_plugin.h"

namespace spa::mesh {
namespace {

constexpr const char* kPluginFile = "libspa_open3d.so";

std::vector<fs::path> candidates() {
  if (const char* env = std::getenv("SPA_OPEN3D_PLUGIN"); env && *env) return {fs::path(env)};
  std::vector<fs::path> out;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) out.push_back(exe.parent_path() / kPluginFile);
#ifdef SPA_PLUGIN_BUILD_DIR
  out.push_back(fs::path(SPA_PLUGIN_BUILD_DIR) / kPluginFile);  // tests and tools in build/ sub-folders
#endif
  return out;
}

struct Loaded {
  const Open3dApi* api = nullptr;
  std::string why;
};

Loaded load() {
  Loaded r;
  std::string tried;
  for (const fs::path& p : candidates()) {
    tried += (tried.empty() ? "" : ", ") + p.string();
    std::error_code ec;
    if (!fs::exists(p, ec)) continue;
    void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      r.why = fmt::format("the Open3D plugin {} does not load: {}", p.string(), dlerror());
      return r;
    }
    using Fn = const Open3dApi* (*)();
    auto fn = reinterpret_cast<Fn>(dlsym(handle, "spa_open3d_plugin_api"));
    const Open3dApi* api = fn ? fn() : nullptr;
    if (!api || api->version != Open3dApi::kVersion) {
      r.why = fmt::format("{} is not a compatible spa Open3D plugin (API version {}, expected {})", p.string(),
                          api ? api->version : -1, Open3dApi::kVersion);
      return r;
    }
    r.api = api;
    return r;
  }
  r.why = fmt::format(
      "the Open3D plugin ({}) is not installed; looked in: {}. Build it with `scripts/build.sh spa_open3d` (it "
      "needs libopen3d-dev), point SPA_OPEN3D_PLUGIN at it, or use the spectral mesher",
      kPluginFile, tried);
  return r;
}

}  // namespace

const Open3dApi* try_open3d_api(std::string* why) {
  static std::once_flag once;
  static Loaded loaded;
  std::call_once(once, [] { loaded = load(); });
  if (why) *why = loaded.why;
  return loaded.api;
}

const Open3dApi& open3d_api() {
  std::string why;
  const Open3dApi* api = try_open3d_api(&why);
  SPA_CHECK(api != nullptr, "{}", why);
  return *api;
}

}  // namespace spa::mesh
