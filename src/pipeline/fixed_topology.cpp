#include "spa/pipeline/fixed_topology.h"

#include <ATen/Parallel.h>

#include <cmath>

#include "spa/core/error.h"
#include "spa/core/progress.h"
#include "spa/geometry/knn.h"

namespace spa::pipeline {

FixedTopology fixed_topology(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options) {
  torch::NoGradGuard no_grad;
  RestSurface rest = rest_surface(avatar, model, options);
  FixedTopology ft;
  ft.mesh = std::move(rest.mesh);
  ft.part_labels = std::move(rest.part_labels);
  ft.rest_points = std::move(rest.points.points);
  const int64_t V = ft.mesh.num_vertices();
  ft.k = std::max(1, std::min<int>(options.weight_neighbours, static_cast<int>(ft.rest_points.rows())));
  ft.index.assign(V * ft.k, 0);
  ft.weight.assign(V * ft.k, 0.f);
  const geometry::KdTree tree(ft.rest_points);
  std::vector<float> d2(ft.k);
  for (int64_t v = 0; v < V; ++v) {
    int64_t* idx = &ft.index[v * ft.k];
    float* w = &ft.weight[v * ft.k];
    const int found = tree.knn(ft.mesh.vertices.row(v).data(), ft.k, idx, d2.data());
    float sum = 0;
    for (int i = 0; i < found; ++i) sum += (w[i] = 1.0f / std::max(std::sqrt(d2[i]), 1e-6f));
    for (int i = 0; i < found; ++i) w[i] /= sum;  // missing neighbours keep weight 0
  }
  return ft;
}

MatX3f fixed_topology_vertices(const FixedTopology& ft, const MatX3f& posed) {
  SPA_CHECK(posed.rows() == ft.rest_points.rows(), "fixed topology: {} posed points, expected {}", posed.rows(),
            ft.rest_points.rows());
  MatX3f out = ft.mesh.vertices;
  for (int64_t v = 0; v < out.rows(); ++v)
    for (int i = 0; i < ft.k; ++i) {
      const int64_t p = ft.index[v * ft.k + i];
      out.row(v) += ft.weight[v * ft.k + i] * (posed.row(p) - ft.rest_points.row(p));
    }
  return out;
}

Mesh fixed_topology_frame(const FixedTopology& ft, const MatX3f& posed) {
  Mesh m = ft.mesh;
  m.vertices = fixed_topology_vertices(ft, posed);
  m.normals = per_vertex_normals(m.vertices, m.faces);
  m.labels = ft.part_labels;
  return m;
}

exporter::BakedReport export_baked_glb(const CompositeAvatar& avatar, const body::SmplxModel& model,
                                       const FixedTopology& ft, const std::vector<MotionFrame>& frames, double fps,
                                       int every, const fs::path& path) {
  SPA_CHECK(every >= 1, "--keyframes {}: a key frame every K frames needs K >= 1", every);
  SPA_CHECK(!frames.empty() && fps > 0, "baked export: {} frames at {} fps", frames.size(), fps);
  exporter::BakedMesh b;
  b.mesh = ft.mesh;
  b.part_labels = ft.part_labels;
  std::vector<size_t> keys;
  for (size_t f = 0; f < frames.size(); f += every) keys.push_back(f);
  if (keys.back() != frames.size() - 1) keys.push_back(frames.size() - 1);
  Progress progress("bake", static_cast<int64_t>(keys.size()));
  for (size_t f : keys) {
    b.keys.push_back(fixed_topology_vertices(ft, pose_composite(avatar, model, frames[f].params).points));
    b.times.push_back(f / fps);
    progress.tick(1, frames[f].name);
  }
  progress.finish();
  return exporter::write_baked_glb(path, b);
}

}  // namespace spa::pipeline
