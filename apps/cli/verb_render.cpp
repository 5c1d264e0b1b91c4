// spa render: offscreen CPU rendering of a mesh or point cloud to PNG (issue #6).
#include <fmt/format.h>

#include <cmath>
#include <cstdio>

#include "spa/cli/cli_util.h"
#include "spa/cli/verbs.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/io/image_io.h"
#include "spa/io/mesh_io.h"
#include "spa/pipeline/animate.h"
#include "spa/render/renderer.h"

namespace spa::cli {

namespace {
void parse_size(const std::string& s, int* w, int* h) {
  const auto x = s.find_first_of("xX");
  SPA_CHECK(x != std::string::npos, "--size: expected WxH (for example 512x512), got '{}'", s);
  try {
    size_t a = 0, b = 0;
    *w = std::stoi(s.substr(0, x), &a);
    *h = std::stoi(s.substr(x + 1), &b);
    SPA_CHECK(a == x && b == s.size() - x - 1, "--size: expected WxH, got '{}'", s);
  } catch (const std::logic_error&) {
    SPA_THROW("--size: expected WxH (for example 512x512), got '{}'", s);
  }
  SPA_CHECK(*w > 0 && *h > 0, "--size: width and height must be positive, got '{}'", s);
}
}  // namespace

int verb_render(const Args& args) {
  CLI::App app{"Render a mesh or a point cloud to PNG (CPU ray casting with Embree).", "spa render"};
  std::string mesh_path, points_path, compare_path, out, size = "512x512", avatar_dir, motion, model_path;
  int frame = 0;
  render::RenderOptions ro;
  int turntable = 0, columns = 0;
  CommonOptions common;
  auto* mesh_opt = app.add_option("--mesh", mesh_path, "Mesh to render (.ply, .obj)");
  auto* points_opt = app.add_option("--points", points_path, "Point cloud to render (.ply; faces are ignored)");
  auto* avatar_opt = app.add_option("--avatar", avatar_dir, "Avatar folder to pose, mesh and render");
  mesh_opt->excludes(points_opt);
  avatar_opt->excludes(mesh_opt)->excludes(points_opt);
  app.add_option("--motion", motion, "--avatar: motion source (take folder, AMASS .npz, params file); default: its template pose");
  app.add_option("--frame", frame, "--avatar: frame index within --motion")->capture_default_str();
  app.add_option("--model", model_path, "--avatar: SMPL-X model file (default: the one it was trained with)");
  app.add_option("--compare", compare_path,
                 "Ground truth to show beside the input (same camera), captioned 'prediction' | 'ground truth'");
  app.add_option("--out", out, "Output PNG")->required();
  app.add_option("--color", ro.color, "vertex | texture | labels | normals | grey")
      ->check(CLI::IsMember(render::color_modes()))
      ->capture_default_str();
  app.add_option("--turntable", turntable, "Render N views around the vertical axis as a contact sheet");
  app.add_option("--columns", columns, "Contact sheet columns (default: about square)");
  app.add_option("--size", size, "Image (or contact-sheet cell) size WxH")->capture_default_str();
  app.add_option("--yaw", ro.yaw_deg, "Camera yaw in degrees (0 = front, +Z)")->capture_default_str();
  app.add_option("--pitch", ro.pitch_deg, "Camera pitch in degrees (positive looks down)")->capture_default_str();
  app.add_option("--fov", ro.fov_deg, "Vertical field of view in degrees (0 = orthographic)")->capture_default_str();
  app.add_option("--supersample", ro.supersample, "Rays per pixel per axis (anti-aliasing)")->capture_default_str();
  app.add_option("--point-radius", ro.point_radius, "Point sphere radius in metres (0 = from the spacing)");
  add_common_options(app, common);
  app.footer(
      "Examples:\n"
      "  spa render --mesh scan.ply --out scan.png --color labels --turntable 8\n"
      "  spa render --mesh pred.ply --compare gt/canonical_scan.ply --out compare.png\n"
      "  spa render --avatar avatar --motion subj/test/Take1 --frame 3 --out posed.png --turntable 4\n"
      "  spa render --avatar avatar --out parts.png --color labels");
  if (auto rc = parse_args(app, args)) return *rc;
  apply_common_options(common);
  if (mesh_path.empty() && points_path.empty() && avatar_dir.empty()) {
    std::fprintf(stderr, "spa render: give --mesh FILE, --points FILE or --avatar DIR\nRun 'spa render --help' for usage.\n");
    return 2;
  }
  if (turntable < 0 || columns < 0) {
    std::fprintf(stderr, "spa render: --turntable and --columns must be >= 0\n");
    return 2;
  }
  parse_size(size, &ro.width, &ro.height);

  const bool from_avatar = !avatar_dir.empty();
  const bool as_points = !points_path.empty() || (from_avatar && ro.color == "labels");
  const std::string input = from_avatar ? avatar_dir : !points_path.empty() ? points_path : mesh_path;
  Mesh mesh = from_avatar ? pipeline::posed_avatar_mesh(avatar_dir, model_path, motion, frame, ro.color == "labels")
                          : io::read_mesh(input);
  if (as_points) mesh.faces.resize(0, 3);
  SPA_CHECK(as_points || mesh.num_faces() > 0, "{}: the mesh has no faces; render it with --points {}", input, input);
  auto draw = [&](const Mesh& m, const render::RenderOptions& o) {
    if (turntable > 0) {
      const int cols = columns > 0 ? columns : std::max(1, static_cast<int>(std::ceil(std::sqrt(double(turntable)))));
      return render::render_turntable(m, turntable, cols, o);
    }
    return m.num_faces() > 0 ? render::render_mesh(m, o) : render::render_points(m, o);
  };

  Image image;
  if (!compare_path.empty()) {
    Mesh gt = io::read_mesh(compare_path);
    if (as_points) gt.faces.resize(0, 3);
    // One frame for both, so sizes compare at a glance.
    Eigen::AlignedBox3f box;
    for (const Mesh* m : {&mesh, &gt})
      for (int64_t v = 0; v < m->num_vertices(); ++v) box.extend(Eigen::Vector3f(m->vertices.row(v)));
    render::RenderOptions o = ro;
    if (turntable == 0) o.frame_box = box;
    image = render::side_by_side({draw(mesh, o), draw(gt, o)}, {"prediction", "ground truth"}, ro.background);
  } else {
    image = draw(mesh, ro);
  }
  io::write_png(out, image);
  log::info("wrote {} ({}x{})", out, image.width, image.height);
  return 0;
}

}  // namespace spa::cli
