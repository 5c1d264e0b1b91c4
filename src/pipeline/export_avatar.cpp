#include "spa/pipeline/export_avatar.h"

#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/knn.h"
#include "spa/pipeline/animate.h"

namespace spa::pipeline {

exporter::RiggedMesh avatar_rig(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options) {
  torch::NoGradGuard no_grad;
  const auto& first = *avatar.components.front().geometry;
  auto rest = body::SmplxParams::zeros(1, model.num_betas(), model.num_expression());
  rest.betas = first.mean_betas.reshape({1, -1}).to(torch::kFloat32).narrow(1, 0, model.num_betas());
  const PosedComposite posed = pose_composite(avatar, model, rest);

  // Skinning weights [N,J] of every point, from its geometry source's LBSNet at its template position.
  std::vector<torch::Tensor> w;
  for (const auto& c : avatar.components) {
    if (c.indices.numel() == 0) continue;
    auto& net = const_cast<nn::LbsNet&>(c.geometry->lbs_net);  // forward is logically const
    const auto pts = c.geometry->points.index_select(0, c.indices.to(c.geometry->points.device()));
    w.push_back(net->forward(pts.unsqueeze(0))[0].to(torch::kCPU, torch::kFloat32));
  }
  const auto weights = torch::cat(w).contiguous();  // [N,J]
  const int64_t J = weights.size(1);

  exporter::RiggedMesh rig;
  rig.mesh = mesh::reconstruct_surface(posed.points, posed.normals, options.mesher);
  rig.mesh.colors = aggregate_vertex_colors(rig.mesh.vertices, posed.points, posed.colors, options.weight_neighbours);
  const geometry::KdTree tree(posed.points);
  const int k = options.weight_neighbours;
  rig.weights = MatXf::Zero(rig.mesh.num_vertices(), J);
  const float* W = weights.data_ptr<float>();
  std::vector<int64_t> idx(k);
  std::vector<float> d2(k);
  for (int64_t v = 0; v < rig.mesh.num_vertices(); ++v) {
    const int found = tree.knn(rig.mesh.vertices.row(v).data(), k, idx.data(), d2.data());
    float wsum = 0;
    for (int i = 0; i < found; ++i) {
      const float iw = 1.0f / std::max(std::sqrt(d2[i]), 1e-6f);
      for (int64_t j = 0; j < J; ++j) rig.weights(v, j) += iw * W[idx[i] * J + j];
      wsum += iw;
    }
    rig.weights.row(v) /= std::max(wsum, 1e-12f);
  }
  const auto out = model.forward(rest);
  rig.rest_joints = to_matx3f(out.rest_joints[0]);
  rig.parents = model.parents();
  return rig;
}

void export_avatar_glb(const CompositeAvatar& avatar, const body::SmplxModel& model, const fs::path& path,
                       const ExportOptions& options) {
  exporter::write_glb(path, avatar_rig(avatar, model, options));
}

}  // namespace spa::pipeline
