#include "spa/mesh/mesher.h"

#include <Eigen/Geometry>
#include <ATen/Parallel.h>

#include <cmath>
#include <numeric>

#include "heap_probe.h"
#include "spa/core/error.h"
#include "spa/core/log.h"
#include "spa/core/stopwatch.h"
#include "spa/geometry/knn.h"
#include "spa/mesh/face_subset.h"
#include "spa/mesh/marching_cubes.h"
#include "spa/mesh/open3d_plugin.h"
#include "spa/mesh/point_projection.h"
#include "spa/mesh/shell_thickening.h"
#include "spa/mesh/spectral_poisson.h"

namespace spa::mesh {
namespace {

void validate_input(const MatX3f& points, const MatX3f& normals) {
  SPA_CHECK(points.rows() >= kMinPoints, "reconstruct_surface: got {} points, need at least {}", points.rows(),
            kMinPoints);
  SPA_CHECK(normals.rows() == points.rows(),
            "reconstruct_surface: normals has {} rows, expected {} (one per point)", normals.rows(), points.rows());
  for (int64_t i = 0; i < points.rows(); ++i) {
    SPA_CHECK(points.row(i).allFinite(), "reconstruct_surface: point {} is not finite ({}, {}, {})", i, points(i, 0),
              points(i, 1), points(i, 2));
    SPA_CHECK(normals.row(i).allFinite(), "reconstruct_surface: normal {} is not finite ({}, {}, {})", i,
              normals(i, 0), normals(i, 1), normals(i, 2));
    SPA_CHECK(normals.row(i).squaredNorm() > 1e-20f, "reconstruct_surface: normal {} is zero", i);
  }
  const Eigen::Vector3f ext = points.colwise().maxCoeff() - points.colwise().minCoeff();
  SPA_CHECK(ext.maxCoeff() > 1e-6f,
            "reconstruct_surface: the {} points are (nearly) identical (box {} x {} x {} m); need a spread-out sample",
            points.rows(), ext[0], ext[1], ext[2]);
}

// Keeps the faces of components that have input points nearby, enclose a volume and are not tiny
// next to the largest unless points support them; returns the number of components removed.
int drop_far_components(const MatX3f& points, const MatX3f& normals, double cell, double voxel, double min_fraction,
                        int min_points, Mesh* m) {
  const int64_t V = m->num_vertices(), F = m->num_faces();
  if (F == 0) return 0;
  std::vector<int> parent(V);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int64_t f = 0; f < F; ++f) {
    const int a = find(m->faces(f, 0));
    parent[find(m->faces(f, 1))] = a;
    parent[find(m->faces(f, 2))] = a;
  }
  // Occupancy of coarse cells holding a point, dilated by one cell.
  const Eigen::Vector3f lo = points.colwise().minCoeff().array() - float(2 * cell);
  const Eigen::Vector3f hi = points.colwise().maxCoeff().array() + float(2 * cell);
  int d[3];
  for (int k = 0; k < 3; ++k) d[k] = static_cast<int>(std::ceil((hi[k] - lo[k]) / cell)) + 1;
  std::vector<uint8_t> occ(size_t(d[0]) * d[1] * d[2], 0);
  auto cell_index = [&](const float* p, int* c) {
    for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::floor((p[k] - lo[k]) / cell));
  };
  for (int64_t i = 0; i < points.rows(); ++i) {
    int c[3];
    cell_index(points.row(i).data(), c);
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int e = -1; e <= 1; ++e)
          occ[(size_t(c[0] + a) * d[1] + (c[1] + b)) * d[2] + (c[2] + e)] = 1;
  }
  // Signed volume per component: flipped normals leave small inverted pockets (negative volume),
  // and a body has no cavities.
  std::vector<double> volume(V, 0.0);
  for (int64_t f = 0; f < F; ++f) {
    const Eigen::Vector3d a = m->vertices.row(m->faces(f, 0)).cast<double>();
    const Eigen::Vector3d b = m->vertices.row(m->faces(f, 1)).cast<double>();
    const Eigen::Vector3d c = m->vertices.row(m->faces(f, 2)).cast<double>();
    volume[find(m->faces(f, 0))] += a.dot(b.cross(c)) / 6.0;
  }
  std::vector<int> near(V, 0), total(V, 0);
  for (int64_t v = 0; v < V; ++v) {
    const int r = find(static_cast<int>(v));
    int c[3];
    cell_index(m->vertices.row(v).data(), c);
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && c[k] >= 0 && c[k] < d[k];
    ++total[r];
    if (inside && occ[(size_t(c[0]) * d[1] + c[1]) * d[2] + c[2]]) ++near[r];
  }
  // Small closed bubbles come from flipped normals and noise: a human is one connected surface,
  // so pieces under `min_fraction` of the largest are dropped too, unless at least `min_points`
  // input points lie on them (within a voxel) with normals agreeing with theirs: sparse points can
  // detach a real fingertip, while a bubble grows around a single flipped normal. Pockets with
  // negative volume (cavities) always go.
  const int largest = *std::max_element(total.begin(), total.end());
  const auto plausible = [&](int r) { return 2 * near[r] >= total[r] && volume[r] > 0; };  // r: a root
  const auto small = [&](int r) { return total[r] < min_fraction * largest; };
  std::vector<int> small_vertices;
  for (int64_t v = 0; v < V; ++v) {
    const int r = find(static_cast<int>(v));
    if (plausible(r) && small(r)) small_vertices.push_back(static_cast<int>(v));
  }
  std::vector<int> support(V, 0);
  if (!small_vertices.empty() && min_points > 0) {
    MatX3f sv(static_cast<int64_t>(small_vertices.size()), 3);
    for (size_t i = 0; i < small_vertices.size(); ++i) sv.row(i) = m->vertices.row(small_vertices[i]);
    const MatX3f vn = per_vertex_normals(m->vertices, m->faces);
    const geometry::KdTree tree(sv);
    const float r2 = static_cast<float>(voxel * voxel);
    for (int64_t p = 0; p < points.rows(); ++p) {
      float d2 = 0;
      const int64_t i = tree.nearest(points.row(p).data(), &d2);
      if (i < 0 || d2 > r2) continue;
      const int v = small_vertices[static_cast<size_t>(i)];
      if (normals.row(p).dot(vn.row(v)) > 0.5f * normals.row(p).norm()) ++support[find(v)];
    }
  }
  std::vector<char> keep(V, 0);
  int removed = 0;
  for (int64_t v = 0; v < V; ++v)
    if (total[v] > 0) {
      keep[v] = plausible(static_cast<int>(v)) && (!small(static_cast<int>(v)) || support[v] >= min_points);
      removed += !keep[v];
    }
  if (removed == 0) return 0;
  std::vector<uint8_t> keep_face(static_cast<size_t>(F));
  for (int64_t f = 0; f < F; ++f) keep_face[static_cast<size_t>(f)] = keep[find(m->faces(f, 0))];
  keep_faces(keep_face, m);
  return removed;
}

// Drops the faces whose centre lies farther than `distance` from every point, then the vertices
// no face uses; returns the number of faces dropped. Where the points have a hole (a scan's
// unseen inside of a skirt), the solve spans it with a cap the points never asked for.
int64_t trim_far_faces(const MatX3f& points, double distance, Mesh* m) {
  const int64_t F = m->num_faces();
  if (F == 0) return 0;
  const geometry::KdTree tree(points);
  const float r2 = static_cast<float>(distance * distance);
  std::vector<uint8_t> keep(static_cast<size_t>(F), 1);
  at::parallel_for(0, F, 4096, [&](int64_t begin, int64_t end) {
    for (int64_t f = begin; f < end; ++f) {
      const Eigen::RowVector3f c =
          (m->vertices.row(m->faces(f, 0)) + m->vertices.row(m->faces(f, 1)) + m->vertices.row(m->faces(f, 2))) / 3.0f;
      float d2 = 0;
      keep[static_cast<size_t>(f)] = tree.nearest(c.data(), &d2) >= 0 && d2 <= r2;
    }
  });
  return keep_faces(keep, m);
}

Mesh spectral(const MatX3f& points, const MatX3f& normals, const MesherOptions& o, MesherStats* st) {
  SPA_CHECK(o.project_to_points >= -1 && o.project_to_points <= 1,
            "reconstruct_surface: project_to_points {} must be -1 (auto), 0 or 1", o.project_to_points);
  SPA_CHECK(o.shell_voxels >= 0, "reconstruct_surface: shell_voxels {} must be >= 0", o.shell_voxels);
  SPA_CHECK(o.shell_target_voxels >= 0, "reconstruct_surface: shell_target_voxels {} must be >= 0",
            o.shell_target_voxels);
  SPA_CHECK(o.shell_crossed_voxels >= 0, "reconstruct_surface: shell_crossed_voxels {} must be >= 0",
            o.shell_crossed_voxels);
  SPA_CHECK(o.trim_voxels >= 0, "reconstruct_surface: trim_voxels {} must be >= 0", o.trim_voxels);
  SpectralOptions so;
  so.voxel_size = o.voxel_size;
  so.resolution = o.resolution;
  so.sigma_voxels = o.sigma_voxels;
  so.density_weights = o.density_weights;
  // Thin sheets (a skirt thinner than two voxels) cancel in the solve: push their two sides apart
  // first, bring the vertices back after marching cubes.
  ShellThickening thick;
  const MatX3f* solve_points = &points;
  double t = now_s();
  if (o.shell_voxels > 0) {
    const auto [h, spacing] = spectral_voxel_and_spacing(points, so);
    so.spacing = spacing;
    ShellThickeningOptions to;
    to.detect = o.shell_voxels * h;
    to.target = std::max(o.shell_target_voxels, o.shell_voxels) * h;
    to.crossed = std::min(o.shell_crossed_voxels * h, 0.5 * to.target);
    to.lateral = std::max(1.5 * spacing, h);
    to.smoothing = std::max(2 * spacing, 1.5 * h);
    thick = thicken_thin_shells(points, normals, to);
    st->thickened_points = thick.thin_points;
    st->thinnest_sheet = thick.min_thickness;
    if (thick.thin_points > 0) solve_points = &thick.points;
  }
  st->stage_seconds["thin_shells"] = now_s() - t;
  SpectralField field = spectral_poisson_field(*solve_points, normals, so);
  st->stage_seconds["splat"] = field.splat_s;
  st->stage_seconds["fft"] = field.fft_s;
  st->stage_seconds["solve"] = field.solve_s;
  for (int d = 0; d < 3; ++d) st->grid[d] = field.view.dims[d];
  st->voxel_size = field.view.h;
  Mesh m;
  t = now_s();
  marching_cubes(field.view, field.iso, &m.vertices, &m.faces);
  st->stage_seconds["marching_cubes"] = now_s() - t;
  field.storage.reset();
  t = now_s();
  if (o.drop_far_components)
    st->removed_components = drop_far_components(*solve_points, normals, std::max(4 * field.view.h, 2 * field.spacing),
                                                 field.view.h, o.min_component_fraction, o.min_component_points, &m);
  st->stage_seconds["components"] = now_s() - t;
  if (thick.thin_points > 0 && m.num_faces() > 0) {
    t = now_s();
    m.normals = per_vertex_normals(m.vertices, m.faces);
    undo_thickening(thick, std::max(field.spacing, field.view.h), &m);
    st->stage_seconds["thin_shells"] += now_s() - t;
  }
  // Sparse points (spacing above the voxel): the unscreened solve has smoothed the surface off
  // them, so pull the vertices back (what screening does in Kazhdan 2013). Dense points already
  // pin the level set; projecting them measured neutral at +25 % time (BENCHMARKS "mesh").
  const bool project = o.project_to_points == 1 || (o.project_to_points == -1 && field.spacing > field.view.h);
  if (project && m.num_faces() > 0) {
    t = now_s();
    m.normals = per_vertex_normals(m.vertices, m.faces);
    PointProjectionOptions po;
    po.radius = 1.5 * field.spacing;
    po.neighbours = 10;
    po.max_move = field.view.h;
    project_to_points(points, normals, po, &m);
    st->projected = true;
    st->stage_seconds["projection"] = now_s() - t;
  }
  if (o.trim_voxels > 0 && m.num_faces() > 0) {
    t = now_s();
    st->trimmed_faces = trim_far_faces(points, o.trim_voxels * std::max(field.spacing, field.view.h), &m);
    st->stage_seconds["trim"] = now_s() - t;
  }
  if (o.verbose)
    log::info("spectral mesher: grid {}x{}x{}, voxel {:.2f} mm, sigma {:.2f} voxels, spacing {:.2f} mm, {} far "
              "components dropped, {} points of thin sheets (thinnest {:.2f} mm) thickened, {}",
              st->grid[0], st->grid[1], st->grid[2], 1e3 * field.view.h, field.sigma_voxels, 1e3 * field.spacing,
              st->removed_components, st->thickened_points, 1e3 * st->thinnest_sheet,
              project ? "projected onto the points" : "not projected");
  return m;
}

Mesh open3d_poisson(const MatX3f& points, const MatX3f& normals, const MesherOptions& o, MesherStats* st) {
  SPA_CHECK(o.depth >= 1 && o.depth <= 14, "reconstruct_surface: open3d depth {} out of range [1, 14]", o.depth);
  SPA_CHECK(o.trim_quantile >= 0 && o.trim_quantile < 1,
            "reconstruct_surface: trim_quantile {} out of range [0, 1)", o.trim_quantile);
  const Open3dApi& api = open3d_api();  // throws naming where it looked when the plugin is absent
  Mesh m;
  std::vector<double> density;
  double t = now_s();
  const std::string err = api.poisson(points, normals, o.depth, at::get_num_threads(), o.trim_quantile, &m.vertices,
                                      &m.faces, &density);
  SPA_CHECK(err.empty(), "reconstruct_surface (open3d): {}", err);
  st->stage_seconds["poisson"] = now_s() - t;
  VecXf dens(density.size());
  for (size_t i = 0; i < density.size(); ++i) dens[i] = static_cast<float>(density[i]);
  if (dens.rows() == m.vertices.rows()) m.vertex_properties["density"] = std::move(dens);
  return m;
}

}  // namespace

std::vector<std::string> mesher_names() { return {"spectral", "open3d"}; }

Mesh reconstruct_surface(const MatX3f& points, const MatX3f& normals, const MesherOptions& options,
                         MesherStats* stats) {
  const auto names = mesher_names();
  if (std::find(names.begin(), names.end(), options.name) == names.end())
    SPA_THROW("reconstruct_surface: unknown mesher '{}'; valid: spectral, open3d", options.name);
  validate_input(points, normals);
  MesherStats local;
  MesherStats* st = stats ? stats : &local;
  *st = MesherStats{};
  torch::NoGradGuard no_grad;
  detail::HeapProbe probe;
  const double t0 = now_s();
  Mesh m = options.name == "open3d" ? open3d_poisson(points, normals, options, st)
                                    : spectral(points, normals, options, st);
  const double t = now_s();
  m.normals = per_vertex_normals(m.vertices, m.faces);
  st->stage_seconds["normals"] = now_s() - t;
  st->seconds = now_s() - t0;
  st->peak_bytes = probe.stop();
  SPA_CHECK(m.num_faces() > 0, "reconstruct_surface ({}): the surface is empty for {} points", options.name,
            points.rows());
  if (options.verbose) {
    std::string stages;
    for (const auto& [k, v] : st->stage_seconds) stages += fmt::format(" {} {:.3f}s", k, v);
    log::info("reconstruct_surface ({}): {} points -> {} vertices, {} faces in {:.3f} s ({}), peak {:.0f} MB",
              options.name, points.rows(), m.num_vertices(), m.num_faces(), st->seconds, stages,
              st->peak_bytes / 1048576.0);
  }
  return m;
}

}  // namespace spa::mesh
