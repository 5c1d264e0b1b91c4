#include "front_verbs.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <optional>
#include <string>

#include "spa/body/param_arrays.h"
#include "spa/body/parts.h"
#include "spa/body/smplx_eigen.h"
#include "spa/core/log.h"
#include "spa/io/mesh_io.h"
#include "spa/io/ply.h"

namespace spa::front {
namespace {

// `spa pose`'s options for one params file, as verb_pose.cpp declares them.
struct PoseArgs {
  std::string model, params, out, joints;
  bool no_correctives = false, flat_hand_mean = false, color_parts = false, quiet = false, verbose = false;
};

// Parsed when every argument is one the front handles and each value option is given once;
// otherwise nullopt, and spa-cli (CLI11) parses, and reports any usage error, as always.
std::optional<PoseArgs> parse_pose(int argc, char** argv) {
  PoseArgs a;
  struct Value {
    const char* name;
    std::string* to;
  } values[] = {{"--model", &a.model}, {"--params", &a.params}, {"--out", &a.out}, {"--joints", &a.joints}};
  struct Flag {
    const char *name, *alias;
    bool* to;
  } flags[] = {{"--no-correctives", nullptr, &a.no_correctives}, {"--flat-hand-mean", nullptr, &a.flat_hand_mean},
               {"--color-parts", nullptr, &a.color_parts},       {"--quiet", "-q", &a.quiet},
               {"--verbose", "-v", &a.verbose}};
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    bool known = false;
    for (auto& v : values) {
      const std::string name = v.name;
      std::optional<std::string> value;
      if (arg == name && i + 1 < argc && argv[i + 1][0] != '-') value = argv[++i];
      else if (arg.rfind(name + "=", 0) == 0) value = arg.substr(name.size() + 1);
      if (!value) continue;
      if (!v.to->empty() || value->empty()) return std::nullopt;
      *v.to = *value, known = true;
    }
    for (auto& f : flags)
      if (arg == f.name || (f.alias && arg == f.alias)) *f.to = true, known = true;
    if (!known) return std::nullopt;
  }
  if (a.model.empty() || a.params.empty() || a.out.empty()) return std::nullopt;
  return a;
}

// verb_pose.cpp's single-file path: the params file is read (and a bad one rejected) before the
// body model; the same readers, checks and log lines.
int pose(const PoseArgs& a) {
  log::set_level(a.quiet ? log::Level::Quiet : a.verbose ? log::Level::Verbose : log::Level::Normal);
  const body::ParamArrays arrays = body::read_param_arrays(a.params);
  const auto model = body::SmplxEigen::load(a.model);
  const auto& layout = model.layout();
  const auto checked = body::check_param_arrays(arrays, a.params, layout.ns, layout.nx);
  body::SmplxForwardOptions fo;
  fo.pose_correctives = !a.no_correctives;
  fo.flat_hand_mean = a.flat_hand_mean;
  const auto posed = model.forward(body::frame_params(checked, 0), fo);
  Mesh mesh;
  mesh.vertices = posed.vertices;
  mesh.faces = model.faces();
  mesh.normals = per_vertex_normals(mesh.vertices, mesh.faces);
  const auto& parts = model.vertex_parts();
  mesh.labels = Eigen::Map<const VecXi>(parts.data(), static_cast<int64_t>(parts.size()));
  if (a.color_parts) {
    mesh.colors.resize(mesh.labels.rows(), 3);
    for (int64_t v = 0; v < mesh.labels.rows(); ++v) {
      const auto c = body::part_color(parts[v]);
      mesh.colors.row(v) << c[0], c[1], c[2];
    }
  }
  io::write_mesh(a.out, mesh);
  if (!a.joints.empty()) {
    Mesh joints;
    joints.vertices = posed.joints;
    io::write_ply(a.joints, joints);
  }
  log::info("wrote {} ({} vertices, {} faces)", a.out, mesh.num_vertices(), mesh.num_faces());
  return 0;
}

int model_info(const std::string& path) {
  std::fputs(body::format_model_info(path, body::SmplxEigen::load(path, false).model_info()).c_str(), stdout);
  return 0;
}

}  // namespace

int run_in_front(int argc, char** argv) {
  if (const char* env = std::getenv("SPA_FRONT_EXEC"); env && std::strcmp(env, "1") == 0) return -1;
  if (argc < 2) return -1;
  const std::string verb = argv[1];
  try {
    if (verb == "model-info" && argc == 3 && argv[2][0] != '-') {
      log::set_level(log::Level::Normal);
      return model_info(argv[2]);
    }
    if (verb == "pose") {
      const auto a = parse_pose(argc, argv);
      if (!a || body::is_params_sequence(a->params)) return -1;
      return pose(*a);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "spa %s: error: %s\n", verb.c_str(), e.what());
    return 1;
  }
  return -1;
}

}  // namespace spa::front
