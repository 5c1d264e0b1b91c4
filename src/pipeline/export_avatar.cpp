#include "spa/pipeline/export_avatar.h"

#include "spa/avatar/body_skinning.h"
#include "spa/avatar/pose_avatar.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/geometry/knn.h"
#include "spa/pipeline/animate.h"

namespace spa::pipeline {

body::SmplxParams rest_params(const CompositeAvatar& avatar, const body::SmplxModel& model) {
  const auto& first = *avatar.components.front().geometry;
  auto rest = body::SmplxParams::zeros(1, model.num_betas(), model.num_expression());
  rest.betas = first.mean_betas.reshape({1, -1}).to(torch::kCPU, torch::kFloat32).narrow(1, 0, model.num_betas());
  return rest;
}

RestSurface rest_surface(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options) {
  RestSurface r;
  r.points = pose_composite(avatar, model, rest_params(avatar, model));
  r.mesh = mesh::reconstruct_surface(r.points.points, r.points.normals, options.mesher);
  r.mesh.colors = aggregate_vertex_colors(r.mesh.vertices, r.points.points, r.points.colors, options.weight_neighbours);
  const geometry::KdTree tree(r.points.points);
  r.part_labels.resize(r.mesh.num_vertices());
  for (int64_t v = 0; v < r.mesh.num_vertices(); ++v) {
    int64_t i = 0;
    float d2 = 0;
    tree.knn(r.mesh.vertices.row(v).data(), 1, &i, &d2);
    r.part_labels[v] = r.points.labels[i];
  }
  return r;
}

exporter::RiggedMesh avatar_rig(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options) {
  torch::NoGradGuard no_grad;
  RestSurface rest = rest_surface(avatar, model, options);

  // Skinning weights [N,J] of every point, from its geometry source's LBSNet at its template
  // position, or the body model's on its hands when the source was trained with hand_skinning
  // "body" (what pose_avatar uses).
  std::vector<torch::Tensor> w;
  for (const auto& c : avatar.components) {
    if (c.indices.numel() == 0) continue;
    const avatar::Avatar& g = *c.geometry;
    auto& net = const_cast<nn::LbsNet&>(g.lbs_net);  // forward is logically const
    const auto idx = c.indices.to(g.points.device());
    auto wc = net->forward(g.points.index_select(0, idx).unsqueeze(0))[0].to(torch::kCPU, torch::kFloat32);
    if (g.body_hand_skinning())
      wc = avatar::hand_skinning_of_points(model, g.face_ids.index_select(0, idx), g.barycentrics.index_select(0, idx))
               .blend(wc);
    w.push_back(wc);
  }
  const auto weights = torch::cat(w).contiguous();  // [N,J]
  const int64_t J = weights.size(1);

  exporter::RiggedMesh rig;
  rig.mesh = std::move(rest.mesh);
  rig.part_labels = std::move(rest.part_labels);
  const geometry::KdTree tree(rest.points.points);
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
  const auto out = model.forward(rest_params(avatar, model));
  rig.rest_joints = to_matx3f(out.rest_joints[0]);
  rig.parents = model.parents();
  return rig;
}

exporter::SkeletalClip motion_clip(const CompositeAvatar& avatar, const body::SmplxModel& model,
                                   const std::vector<MotionFrame>& frames, double fps) {
  std::vector<body::SmplxParams> params;
  for (const auto& f : frames) params.push_back(f.params);
  return motion_clip(model, avatar.components.front().geometry->mean_betas, params, fps);
}

exporter::SkeletalClip motion_clip(const body::SmplxModel& model, const torch::Tensor& mean_betas_in,
                                   const std::vector<body::SmplxParams>& frames, double fps) {
  torch::NoGradGuard no_grad;
  SPA_CHECK(!frames.empty(), "motion_clip: the motion has no frames");
  const auto mean_betas = mean_betas_in.to(torch::kCPU, torch::kFloat32).reshape({-1}).narrow(0, 0, model.num_betas());
  const auto parents = model.parents();
  const int64_t T = static_cast<int64_t>(frames.size()), J = static_cast<int64_t>(parents.size());
  exporter::SkeletalClip clip;
  clip.fps = fps;
  clip.rotations.resize(T * J);
  clip.root_translation.resize(T, 3);
  constexpr int64_t kChunk = 64;  // frames per body-model pass (bounds memory)
  for (int64_t s = 0; s < T; s += kChunk) {
    std::vector<body::SmplxParams> part;
    for (int64_t t = s; t < std::min(T, s + kChunk); ++t) part.push_back(frames[t]);
    const auto p = body::SmplxParams::cat(part);
    // A_j = [R_j | t_j - R_j J_j] (global); the rest joints make t_j, the chain makes local rotations.
    const auto A = avatar::subject_bone_transforms(model, p, mean_betas)
                       .to(torch::kCPU, torch::kFloat64).contiguous();
    const auto transl = p.transl.defined() ? p.transl.to(torch::kCPU, torch::kFloat64).contiguous()
                                           : torch::zeros({p.batch(), 3}, torch::kFloat64);
    auto rest = body::SmplxParams::zeros(1, model.num_betas(), model.num_expression());
    rest.betas = mean_betas.reshape({1, -1});
    const auto Jr = model.forward(rest).rest_joints[0].to(torch::kFloat64).contiguous();  // [J,3]
    const double* a = A.data_ptr<double>();
    for (int64_t b = 0; b < p.batch(); ++b) {
      const int64_t t = s + b;
      std::vector<Eigen::Matrix3d> R(J);
      for (int64_t j = 0; j < J; ++j) {
        const double* M = a + (b * J + j) * 16;
        R[j] << M[0], M[1], M[2], M[4], M[5], M[6], M[8], M[9], M[10];
        const Eigen::Matrix3d local = parents[j] < 0 ? R[j] : Eigen::Matrix3d(R[parents[j]].transpose() * R[j]);
        clip.rotations[t * J + j] = Eigen::Quaternionf(Eigen::Quaterniond(local).normalized().cast<float>());
      }
      // Root: t_0 = A_0 translation + R_0 J_0, plus the frame's world translation.
      const double* M0 = a + b * J * 16;
      const Eigen::Vector3d J0(Jr[0][0].item<double>(), Jr[0][1].item<double>(), Jr[0][2].item<double>());
      const Eigen::Vector3d t0 = Eigen::Vector3d(M0[3], M0[7], M0[11]) + R[0] * J0 +
                                 Eigen::Vector3d(transl[b][0].item<double>(), transl[b][1].item<double>(), transl[b][2].item<double>());
      clip.root_translation.row(t) = t0.cast<float>().transpose();
    }
  }
  return clip;
}

void export_avatar_glb(const CompositeAvatar& avatar, const body::SmplxModel& model, const fs::path& path,
                       const ExportOptions& options, const std::vector<MotionFrame>& motion, double fps) {
  const auto rig = avatar_rig(avatar, model, options);
  if (motion.empty()) return exporter::write_glb(path, rig);
  const auto clip = motion_clip(avatar, model, motion, fps);
  exporter::write_glb(path, rig, &clip);
}

}  // namespace spa::pipeline
