#include "spa/avatar/body_correctives.h"

#include "spa/avatar/shape_str.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"

namespace spa::avatar {
namespace {

// Area-weighted vertex normals of B meshes sharing faces: v [B,V,3], faces [F,3] int64 -> [B,V,3] unit.
torch::Tensor vertex_normals(const torch::Tensor& v, const torch::Tensor& faces) {
  const auto a = v.index_select(1, faces.select(1, 0)), b = v.index_select(1, faces.select(1, 1)),
             c = v.index_select(1, faces.select(1, 2));
  const auto fn = torch::cross(b - a, c - a, -1);  // [B,F,3], length twice the area
  auto vn = torch::zeros_like(v);
  for (int k = 0; k < 3; ++k) vn.index_add_(1, faces.select(1, k), fn);
  return vn / vn.norm(2, -1, true).clamp_min(1e-12);
}

// Blended rest-to-pose rotation of every vertex, sum_j w_vj R_j: [B,V,3,3].
torch::Tensor vertex_rotations(const body::SmplxModel& model, const torch::Tensor& A) {
  const int64_t B = A.size(0), J = A.size(1), V = model.num_vertices();
  const auto R = A.narrow(2, 0, 3).narrow(3, 0, 3).reshape({B, J, 9});
  return torch::matmul(model.lbs_weights().to(A.options()), R).view({B, V, 3, 3});
}

}  // namespace

torch::Tensor rest_correctives(const body::SmplxModel& model, const torch::Tensor& A) {
  const int64_t J = model.num_joints(), V = model.num_vertices();
  SPA_CHECK(A.dim() == 4 && A.size(1) == J && A.size(2) == 4 && A.size(3) == 4,
            "rest_correctives: bone transforms must be [B,{},4,4], got {}", J, shape_str(A.sizes()));
  SPA_CHECK(model.posedirs().size(0) == 9 * (J - 1), "rest_correctives: posedirs has {} rows, expected {}",
            model.posedirs().size(0), 9 * (J - 1));
  const int64_t B = A.size(0);
  const auto Rg = A.narrow(2, 0, 3).narrow(3, 0, 3);  // [B,J,3,3] global rotations
  std::vector<int64_t> par(model.parents().begin() + 1, model.parents().end());
  const auto parents = torch::tensor(par, torch::kInt64).to(A.device());
  const auto Rp = Rg.index_select(1, parents);                       // [B,J-1,3,3]
  const auto local = torch::matmul(Rp.transpose(-1, -2), Rg.narrow(1, 1, J - 1));  // R_parent^T R_j
  const auto feature = (local - torch::eye(3, A.options())).reshape({B, 9 * (J - 1)});
  return torch::matmul(feature, model.posedirs().to(A.options())).view({B, V, 3});
}

CorrectiveField corrective_field(const body::SmplxModel& model, const body::SmplxParams& params,
                                 const torch::Tensor& mean_betas, const torch::Tensor& A_template) {
  SPA_CHECK(A_template.dim() == 3 && A_template.size(0) == model.num_joints(),
            "corrective_field: A_template must be [{},4,4], got {}", model.num_joints(), shape_str(A_template.sizes()));
  const int64_t B = params.batch();
  body::SmplxParams p = params;
  p.betas = mean_betas.to(params.body_pose.device(), torch::kFloat32).unsqueeze(0).expand({B, -1}).contiguous();
  p.transl = torch::zeros({B, 3}, params.body_pose.options().dtype(torch::kFloat32));
  const auto out = model.forward(p);
  const auto P = rest_correctives(model, out.A);
  const auto Pt = rest_correctives(model, A_template.to(out.A.options()).unsqueeze(0));
  CorrectiveField f;
  f.offset = torch::matmul(vertex_rotations(model, out.A), (P - Pt).unsqueeze(-1)).squeeze(-1);
  const auto faces = model.faces().to(out.vertices.device());
  const auto with = vertex_normals(out.vertices, faces), without = vertex_normals(out.vertices - f.offset, faces);
  f.turn = torch::cross(without, with, -1);
  return f;
}

CorrectiveField point_correctives(const CorrectiveField& field, const BodyAnchors& anchors) {
  return {anchors.gather(field.offset), anchors.gather(field.turn)};
}

void apply_correctives(const CorrectiveField& at, torch::Tensor& points, torch::Tensor& normals) {
  SPA_CHECK(at.offset.sizes() == points.sizes() && at.turn.sizes() == normals.sizes(),
            "apply_correctives: correctives {} / {} for points {} / normals {}", shape_str(at.offset.sizes()),
            shape_str(at.turn.sizes()), shape_str(points.sizes()), shape_str(normals.sizes()));
  points = points + at.offset;
  // Rodrigues with w = axis * sin: n cos + w x n + w (w.n) / (1 + cos), exact for the body's own
  // vertex normals (turns up to 90 degrees), no division by a small sine.
  const auto& w = at.turn;
  const auto c = (1 - w.pow(2).sum(-1, true)).clamp_min(0).sqrt();
  const auto n = normals * c + torch::cross(w, normals, -1) + w * (w * normals).sum(-1, true) / (1 + c);
  normals = n / n.norm(2, -1, true).clamp_min(1e-12);
}

bool uses_body_correctives(const Avatar& avatar) {
  return avatar.config.is_object() && avatar.config.value("body_correctives", false);
}

torch::Tensor template_body_vertices(const Avatar& avatar, const body::SmplxModel& model) {
  torch::NoGradGuard no_grad;
  auto p = body::SmplxParams::zeros(1, model.num_betas(), model.num_expression());
  p.betas = avatar.mean_betas.to(torch::kCPU, torch::kFloat32).reshape({1, -1});
  if (avatar.template_expression.defined())
    p.expression = avatar.template_expression.to(torch::kCPU, torch::kFloat32).reshape({1, -1});
  body::SmplxForwardOptions fo;
  fo.pose_correctives = false;  // the rest pose's are zero
  const auto rest = model.forward(p, fo).v_shaped;  // [1,V,3]
  const auto A = avatar.A_template.to(torch::kCPU, torch::kFloat32).unsqueeze(0);
  const auto v = rest + rest_correctives(model, A);
  const int64_t V = model.num_vertices(), J = model.num_joints();
  const auto T = torch::matmul(model.lbs_weights(), A.narrow(2, 0, 3).reshape({1, J, 12})).view({1, V, 3, 4});
  return (torch::matmul(T.narrow(3, 0, 3), v.unsqueeze(-1)).squeeze(-1) + T.select(3, 3))[0];
}

BodyAnchors point_body_anchors(const torch::Tensor& points, const torch::Tensor& face_ids,
                               const torch::Tensor& barycentrics, const MatX3i& body_faces,
                               const MatX3f& template_body) {
  const auto fi = face_ids.to(torch::kCPU, torch::kInt32).contiguous();
  const VecXi ids = Eigen::Map<const VecXi>(fi.data_ptr<int32_t>(), fi.size(0));
  auto anchors = anchors_on_faces(body_faces, ids, to_matx3f(barycentrics.to(torch::kCPU, torch::kFloat32)));
  const auto garment = (fi < 0).nonzero().squeeze(1).to(torch::kInt64);
  if (garment.numel() > 0) {
    const auto pts = to_matx3f(points.detach().to(torch::kCPU, torch::kFloat32).index_select(0, garment));
    const auto g = anchors_by_distance(pts, template_body, body_faces, kCorrectiveNear, kCorrectiveFar);
    anchors.vertices.index_copy_(0, garment, g.vertices);
    anchors.weights.index_copy_(0, garment, g.weights);
  }
  return anchors;
}

BodyAnchors avatar_body_anchors(const Avatar& avatar, const body::SmplxModel& model) {
  return point_body_anchors(avatar.points, avatar.face_ids, avatar.barycentrics, to_matx3i(model.faces()),
                            to_matx3f(template_body_vertices(avatar, model)));
}

}  // namespace spa::avatar
