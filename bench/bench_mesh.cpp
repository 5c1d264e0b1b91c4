// spa bench mesh: our spectral mesher vs Open3D's screened Poisson (depth 8 and 9) on the same
// oriented points: time, peak heap, vertices, Chamfer and normal consistency to ground truth,
// topology, and ratios against Open3D depth 9 (issue #7). Inputs: the synthetic mannequin always;
// with --subject, points sampled on a test scan; with --avatar too, the avatar's posed points at that
// frame (both against the scan). Each case also reports the physical floor: reading the points and
// writing the mesh as binary PLY.
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <utility>

#include "bench_suites.h"
#include "bench_util.h"
#include "spa/body/smplx_model.h"
#include "spa/cli/cli_util.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/core/stopwatch.h"
#include "spa/core/torch_eigen.h"
#include "spa/data/xhumans.h"
#include "spa/eval/surface_metrics.h"
#include "spa/geometry/knn.h"
#include "spa/geometry/surface_distance.h"
#include "spa/geometry/surface_sampling.h"
#include "spa/io/mesh_io.h"
#include "spa/synth/analytic_shapes.h"
#include "spa/synth/thin_shells.h"
#include "spa/mesh/mesh_checks.h"
#include "spa/mesh/mesher.h"
#include "spa/pipeline/composite_avatar.h"

namespace spa::bench {
namespace {

struct Case {
  std::string name;
  MatX3f points, normals;
  Mesh gt;
  double voxel_size = 0;  // > 0: ours at this voxel (a garment meshed at a whole body's voxel)
  // Where the distance sits (issue #16): regions of space, by the frame's posed body.
  std::vector<std::pair<std::string, eval::SampleMask>> regions;
};

// Regions of a scan frame by its posed SMPL-X body: hands, head (hair), feet (soles), and what
// lies more than 3 cm from the body (loose garments, a hair bun).
std::vector<std::pair<std::string, eval::SampleMask>> body_regions(const body::SmplxModel& model,
                                                                   const body::SmplxParams& params) {
  torch::NoGradGuard no_grad;
  const MatX3f body = to_matx3f(model.forward(params).vertices[0]);
  const int64_t V = body.rows();
  std::vector<bool> hands(V, false), head(V, false), feet(V, false);
  for (int v : model.hand_vertex_ids()) hands[v] = true;
  const auto& parts = model.vertex_parts();
  const torch::Tensor joint = model.lbs_weights().argmax(1).contiguous();
  const int64_t* jv = joint.data_ptr<int64_t>();
  for (int64_t v = 0; v < V; ++v) {
    head[v] = parts[v] == 0;
    feet[v] = jv[v] == 7 || jv[v] == 8 || jv[v] == 10 || jv[v] == 11;  // ankles and feet
  }
  auto tree = std::make_shared<geometry::KdTree>(body);
  eval::SampleMask far = [tree](const Eigen::Vector3f& x) {
    float d2 = 0;
    tree->nearest(x.data(), &d2);
    return d2 > 0.03f * 0.03f;
  };
  return {{"hands", eval::nearest_vertex_mask(body, hands)},
          {"head (hair)", eval::nearest_vertex_mask(body, head)},
          {"feet (soles)", eval::nearest_vertex_mask(body, feet)},
          {"over 3 cm from the body (loose garment, hair)", far}};
}

struct Run {
  std::string label;
  mesh::MesherOptions options;
  int reps = 1;
};

void run_case(const Case& c, const std::vector<Run>& runs, int64_t metric_samples) {
  std::printf("\n### %s: %ld points, ground truth %ld faces\n\n", c.name.c_str(), long(c.points.rows()),
              long(c.gt.num_faces()));
  struct Row {
    std::string label;
    double seconds;
    mesh::MesherStats stats;
    Mesh m;
    geometry::SurfaceDistance d;
    mesh::TopologyReport topo;
  };
  std::vector<Row> rows;
  for (const Run& r : runs) {
    Row row;
    row.label = r.label;
    std::vector<double> times;
    for (int i = 0; i < std::max(1, r.reps); ++i) {
      mesh::MesherOptions options = r.options;
      if (c.voxel_size > 0 && options.name != "open3d" && options.voxel_size == 0) options.voxel_size = c.voxel_size;
      row.m = mesh::reconstruct_surface(c.points, c.normals, options, &row.stats);
      times.push_back(row.stats.seconds);
    }
    std::sort(times.begin(), times.end());
    row.seconds = times[times.size() / 2];
    row.d = geometry::compare_surfaces(row.m, c.gt, metric_samples);
    row.topo = mesh::check_topology(row.m);
    rows.push_back(std::move(row));
  }
  const Row* ref = nullptr;
  for (const auto& r : rows)
    if (r.label == "open3d depth 9") ref = &r;
  if (!ref) ref = &rows.back();
  Table t({"mesher", "time s", "speed-up vs d9", "peak MB", "vertices", "CD mm", "CD / d9", "NC", "NC / d9",
           "closed+manifold+outward", "components"});
  for (const auto& r : rows)
    t.add({r.label, fmt::format("{:.3f}", r.seconds), fmt::format("{:.1f}x", ref->seconds / r.seconds),
           fmt::format("{:.0f}", r.stats.peak_bytes / 1048576.0), std::to_string(r.m.num_vertices()),
           fmt::format("{:.3f}", r.d.cd_mm), fmt::format("{:.3f}", r.d.cd_mm / ref->d.cd_mm),
           fmt::format("{:.4f}", r.d.nc), fmt::format("{:.4f}", r.d.nc / ref->d.nc),
           r.topo.watertight_outward() ? "yes" : fmt::format("no ({} boundary, {} non-manifold edges)",
                                                            r.topo.boundary_edges, r.topo.nonmanifold_edges),
           std::to_string(r.topo.components)});
  t.print();
  if (!c.regions.empty()) {
    // Both directions per region (20,000 samples a mesh): pred -> gt is what a mesher adds that
    // is not there, gt -> pred what it misses.
    eval::MetricOptions mo;
    mo.samples = 20000;
    Table rt({"region", "mesher", "pred->gt mm", "gt->pred mm", "CD mm", "CD / d9"});
    for (const auto& [name, mask] : c.regions) {
      std::vector<eval::SurfaceMetrics> ms;
      for (const auto& r : rows) {
        try {
          ms.push_back(eval::compare_meshes(r.m, c.gt, mo, &mask));
        } catch (const Error&) {
          ms.push_back({});  // no samples in this region
        }
      }
      const double ref_cd = ms[static_cast<size_t>(ref - rows.data())].cd_mm;
      for (size_t i = 0; i < rows.size(); ++i) {
        const bool empty = ms[i].pred_samples == 0 || ms[i].gt_samples == 0;
        auto mm = [&](double x) { return empty ? std::string("-") : fmt::format("{:.3f}", x); };
        rt.add({i ? "" : name, rows[i].label, mm(ms[i].cd_pred_to_gt_mm), mm(ms[i].cd_gt_to_pred_mm), mm(ms[i].cd_mm),
                ref_cd > 0 && !empty ? fmt::format("{:.3f}", ms[i].cd_mm / ref_cd) : "-"});
      }
    }
    std::printf("\nWhere the distance sits (regions by the frame's posed body, both directions):\n\n");
    rt.print();
  }
  for (const auto& r : rows) {
    std::string stages;
    for (const auto& [k, v] : r.stats.stage_seconds) stages += fmt::format(" {} {:.3f},", k, v);
    std::printf("- %s stages (s, last rep):%s", r.label.c_str(), stages.c_str());
    if (r.stats.grid[0])
      std::printf(" grid %dx%dx%d, voxel %.2f mm%s", r.stats.grid[0], r.stats.grid[1], r.stats.grid[2],
                  1e3 * r.stats.voxel_size, r.stats.projected ? ", projected onto the points" : "");
    if (r.stats.thickened_points)
      std::printf(", %ld points of thin sheets thickened (thinnest %.2f mm)", long(r.stats.thickened_points),
                  1e3 * r.stats.thinnest_sheet);
    std::printf("\n");
  }
  // The physical floor: what any mesher pays to read these points and write its mesh (binary PLY,
  // the animate verb's formats), measured on ours' output.
  const fs::path tmp = fs::temp_directory_path() / fmt::format("spa_bench_mesh_{}", ::getpid());
  fs::create_directories(tmp);
  Mesh pts;
  pts.vertices = c.points;
  pts.normals = c.normals;
  io::write_mesh(tmp / "points.ply", pts);
  auto t0 = Clock::now();
  const Mesh back = io::read_mesh(tmp / "points.ply");
  const double read_s = since(t0);
  t0 = Clock::now();
  io::write_mesh(tmp / "mesh.ply", rows.front().m);
  const double write_s = since(t0);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  SPA_CHECK(back.num_vertices() == c.points.rows(), "bench mesh: points PLY round trip lost points");
  std::printf("- floor (binary PLY, same points): read %ld points %.4f s, write %s's mesh (%ld vertices) %.4f s; "
              "total %.4f s = %.1f %% of %s's time\n",
              long(c.points.rows()), read_s, rows.front().label.c_str(), long(rows.front().m.num_vertices()), write_s,
              read_s + write_s, 100 * (read_s + write_s) / rows.front().seconds, rows.front().label.c_str());
  std::fflush(stdout);
}

// "key=value,key=value" -> spectral mesher options; unknown keys and bad numbers are errors.
mesh::MesherOptions parse_variant(const std::string& text) {
  mesh::MesherOptions o;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    const size_t eq = item.find('=');
    SPA_CHECK(eq != std::string::npos, "bench mesh --ours '{}': '{}' is not key=value", text, item);
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    double x = 0;
    try {
      size_t used = 0;
      x = std::stod(value, &used);
      SPA_CHECK(used == value.size(), "trailing characters");
    } catch (const std::exception&) {
      SPA_THROW("bench mesh --ours '{}': the value of '{}' is '{}', expected a number", text, key, value);
    }
    if (key == "res") o.resolution = static_cast<int>(x);
    else if (key == "voxel_mm") o.voxel_size = 1e-3 * x;
    else if (key == "sigma") o.sigma_voxels = x;
    else if (key == "project") o.project_to_points = static_cast<int>(x);
    else if (key == "density") o.density_weights = x != 0;
    else if (key == "shell") o.shell_voxels = x;
    else if (key == "target") o.shell_target_voxels = x;
    else if (key == "crossed") o.shell_crossed_voxels = x;
    else if (key == "trim") o.trim_voxels = x;
    else SPA_THROW("bench mesh --ours '{}': unknown key '{}'; valid: res, voxel_mm, sigma, project, density, shell, "
                   "target, crossed, trim", text, key);
    start = end + 1;
  }
  return o;
}

}  // namespace

int bench_mesh(const Args& args) {
  CLI::App app("Our spectral mesher vs Open3D screened Poisson (depth 8, 9) on the same points", "spa bench mesh");
  cli::CommonOptions common;
  cli::add_common_options(app, common);
  int64_t n = 51200;
  int reps = 3;
  int64_t metric_samples = 200000;
  std::vector<int> sweep;
  std::vector<double> sigmas;
  std::vector<std::string> variants;
  bool skip_open3d = false, thin = false;
  std::vector<int> depths = {8, 9};
  std::string subject_dir, avatar_dir, model_path;
  int frame = 0;
  app.add_option("--n", n, "points sampled from each synthetic ground truth")->capture_default_str();
  app.add_option("--reps", reps, "repetitions of our mesher (median reported); Open3D runs once")->capture_default_str();
  app.add_option("--metric-samples", metric_samples, "area samples per mesh for CD / NC")->capture_default_str();
  app.add_option("--sweep", sweep, "also run ours at these resolutions (cells along the longest side)");
  app.add_option("--sigma", sigmas, "also run ours with these Gaussian widths (voxels)");
  app.add_option("--ours", variants,
                 "also run ours with these settings combined, e.g. 'res=384,sigma=0.5,project=0' (keys: res, "
                 "voxel_mm, sigma, project, density, shell, target, crossed, trim)");
  app.add_flag("--no-open3d", skip_open3d, "skip Open3D (design sweeps); ratios are then against the last row");
  app.add_option("--depths", depths, "Open3D octree depths to run, e.g. 9,10,11")->delimiter(',')->capture_default_str();
  app.add_flag("--thin", thin, "also: a 3 mm sheet and a 3 mm fluted skirt (exact meshes) at whole-body voxels");
  app.add_option("--subject", subject_dir, "also: points sampled on a test scan of this subject (X-Humans layout)");
  app.add_option("--avatar", avatar_dir, "also: this avatar's posed points at that frame (needs --subject)");
  app.add_option("--model", model_path, "SMPL-X model (default: the avatar's; needed with --subject alone)");
  app.add_option("--frame", frame, "index of the test frame used by --subject / --avatar")->capture_default_str();
  if (auto rc = cli::parse_args(app, args)) return *rc;
  SPA_CHECK(avatar_dir.empty() || !subject_dir.empty(), "bench mesh: --avatar needs --subject (the ground-truth scans)");
  SPA_CHECK(subject_dir.empty() || !avatar_dir.empty() || !model_path.empty(),
            "bench mesh: --subject without --avatar needs --model (to read the frames' SMPL-X fits)");
  cli::apply_common_options(common);

  std::printf("## spa bench mesh\n\n%s\n", machine_line().c_str());
  std::vector<Case> cases;
  {
    Case c;
    c.name = "mannequin (synthetic human, fingers 1.5 cm thick 5 mm apart; gt = its 2 mm marching-cubes mesh)";
    c.gt = synth::mesh_analytic_shape(synth::make_analytic_shape("mannequin"), 0.002);
    synth::sample_mesh_surface(c.gt, n, 11, &c.points, &c.normals);
    cases.push_back(std::move(c));
  }
  if (thin) {
    // Whole-body density: ~6 mm spacing, so ours picks the 4 mm voxel it uses on a 1.8 m body.
    Case sheet;
    sheet.name = "thin sheet 30 x 30 cm, 3 mm thick (exact box mesh), whole-body density (~6 mm spacing), ours at a "
                 "whole body's 4 mm voxel";
    sheet.voxel_size = 0.004;
    sheet.gt = synth::make_thin_sheet(0.3, 0.3, 0.003, 0.01);
    synth::sample_mesh_surface(sheet.gt, 5000, 11, &sheet.points, &sheet.normals);
    cases.push_back(std::move(sheet));
    Case skirt;
    skirt.name = "fluted skirt, 3 mm walls, hem radius 30 cm (exact mesh), whole-body density (~6 mm spacing), ours "
                 "at a whole body's 4 mm voxel";
    skirt.voxel_size = 0.004;
    skirt.gt = synth::make_fluted_skirt();
    synth::sample_mesh_surface(skirt.gt, 45000, 11, &skirt.points, &skirt.normals);
    cases.push_back(std::move(skirt));
  }
  if (!subject_dir.empty()) {
    std::optional<pipeline::CompositeAvatar> avatar;
    if (!avatar_dir.empty()) avatar = pipeline::load_avatar_any(avatar_dir);
    const auto model = avatar ? avatar->load_body_model(model_path) : body::SmplxModel::load(model_path);
    const auto subject = data::open_xhumans(subject_dir);
    SPA_CHECK(frame >= 0 && frame < static_cast<int>(subject.test.size()),
              "bench mesh: --frame {} is out of range: {} has {} test frames", frame, subject_dir, subject.test.size());
    const auto& ref = subject.test[static_cast<size_t>(frame)];
    const data::ScanFrame f = data::load_frame(ref, model);
    Mesh gt = f.scan;
    gt.normals.resize(0, 3);
    Case scan;
    scan.name = fmt::format("test scan {}/{} of {} ({} faces): {} area-weighted samples with the scan's normals",
                            ref.take, ref.frame_id, subject_dir, f.scan.num_faces(), n);
    const auto samples = geometry::sample_surface(f.scan, n, 11);
    scan.points = samples.points;
    scan.normals = samples.normals;
    scan.gt = gt;
    const auto regions = body_regions(model, f.params);
    scan.regions = regions;
    cases.push_back(std::move(scan));
    if (avatar) {
      torch::NoGradGuard no_grad;
      const auto posed = pipeline::pose_composite(*avatar, model, f.params);
      Case a;
      a.name = fmt::format("avatar {} posed at test frame {}/{}: its {} points, against the scan", avatar_dir, ref.take,
                           ref.frame_id, posed.points.rows());
      a.points = posed.points;
      a.normals = posed.normals;
      a.gt = gt;
      a.regions = regions;
      cases.push_back(std::move(a));
    }
  }
  std::vector<Run> runs;
  runs.push_back({"ours (spectral, auto)", {}, reps});
  {
    Run x{"ours, no thin-shell step", {}, reps};
    x.options.shell_voxels = 0;
    runs.push_back(x);
  }
  for (int r : sweep) {
    Run x{fmt::format("ours res {}", r), {}, reps};
    x.options.resolution = r;
    runs.push_back(x);
  }
  for (double s : sigmas) {
    Run x{fmt::format("ours sigma {}", s), {}, reps};
    x.options.sigma_voxels = s;
    runs.push_back(x);
  }
  for (const std::string& v : variants) runs.push_back({"ours " + v, parse_variant(v), reps});
  if (!skip_open3d)
    for (int depth : depths) {
      Run x{fmt::format("open3d depth {}", depth), {}, 1};
      x.options.name = "open3d";
      x.options.depth = depth;
      runs.push_back(x);
    }
  for (const auto& c : cases) run_case(c, runs, metric_samples);
  return 0;
}

}  // namespace spa::bench
