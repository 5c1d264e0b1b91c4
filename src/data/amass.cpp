#include "spa/data/amass.h"

#include "spa/body/rotation.h"
#include "spa/core/error.h"
#include "spa/core/torch_eigen.h"
#include "spa/io/npy_torch.h"
#include "spa/io/npz.h"

namespace spa::data {
namespace {

// Q: the Z-up -> Y-up world change, a rotation by -90 degrees about x ((x, y, z) -> (x, z, -y)).
torch::Tensor zup_to_yup() {
  return torch::tensor({1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, -1.0f, 0.0f}).view({3, 3});
}

// The rest pelvis joint J0 [3] for these betas (rotations pivot about it, docs/METHOD.md section 12, step 6).
torch::Tensor pelvis_rest(const body::SmplxModel& model, const torch::Tensor& betas /*[1,nb]*/) {
  torch::NoGradGuard no_grad;
  body::SmplxParams p = body::SmplxParams::zeros(1, betas.size(1), model.num_expression());
  p.betas = betas;
  return model.forward(p.to(model.device())).rest_joints[0][0].to(torch::kCPU, torch::kFloat);
}

// Changes the world of a [T] batch by rotation Q: root Q R, transl Q (J0 + t) - J0.
void change_world(body::SmplxParams& p, const torch::Tensor& Q, const torch::Tensor& J0) {
  const torch::Tensor R = body::axis_angle_to_matrix(p.global_orient);  // [T,3,3]
  p.global_orient = body::matrix_to_axis_angle(torch::matmul(Q, R)).contiguous();
  p.transl = (torch::matmul(p.transl + J0, Q.t()) - J0).contiguous();
}

torch::Tensor get_2d(const io::NpzMap& z, const std::string& key, int64_t cols, int64_t T, const fs::path& path) {
  auto it = z.find(key);
  if (it == z.end()) return {};
  torch::Tensor t = io::npy_to_tensor(it->second).to(torch::kFloat);
  SPA_CHECK(t.dim() == 2 && t.size(1) == cols && (T < 0 || t.size(0) == T),
            "{}: key '{}' has shape {}, expected ({}, {})", path.string(), key, it->second.shape_str(),
            T < 0 ? std::string("T") : std::to_string(T), cols);
  SPA_CHECK(torch::isfinite(t).all().item<bool>(), "{}: key '{}' contains NaN or Inf", path.string(), key);
  return t.contiguous();
}

}  // namespace

body::SmplxParams read_amass_sequence(const fs::path& path, const body::SmplxModel& model) {
  torch::NoGradGuard no_grad;
  const io::NpzMap z = io::read_npz(path);
  auto keys = [&] {
    std::string s;
    for (const auto& [k, v] : z) s += (s.empty() ? "" : ", ") + k;
    return s;
  };
  SPA_CHECK(z.count("trans"), "{}: key 'trans' is missing (keys present: {})", path.string(), keys());
  const torch::Tensor trans = get_2d(z, "trans", 3, -1, path);
  const int64_t T = trans.size(0);
  SPA_CHECK(T > 0, "{}: the sequence has no frames", path.string());
  torch::Tensor root = get_2d(z, "root_orient", 3, T, path), body = get_2d(z, "pose_body", 63, T, path);
  torch::Tensor hand = get_2d(z, "pose_hand", 90, T, path), jaw = get_2d(z, "pose_jaw", 3, T, path);
  torch::Tensor eye = get_2d(z, "pose_eye", 6, T, path);
  const torch::Tensor poses = get_2d(z, "poses", 165, T, path);
  if (poses.defined()) {  // full pose: global, body 21, jaw, leye, reye, hands (docs/METHOD.md section 12)
    if (!root.defined()) root = poses.slice(1, 0, 3);
    if (!body.defined()) body = poses.slice(1, 3, 66);
    if (!jaw.defined()) jaw = poses.slice(1, 66, 69);
    if (!eye.defined()) eye = poses.slice(1, 69, 75);
    if (!hand.defined()) hand = poses.slice(1, 75, 165);
  }
  SPA_CHECK(root.defined() && body.defined(), "{}: needs root_orient and pose_body (or poses (T, 165)); keys present: {}",
            path.string(), keys());
  const int64_t nb = model.num_betas(), ne = model.num_expression();
  body::SmplxParams p = body::SmplxParams::zeros(T, nb, ne);
  p.global_orient = root.clone();
  p.body_pose = body.clone();
  p.transl = trans.clone();
  if (jaw.defined()) p.jaw_pose = jaw.clone();
  if (eye.defined()) {
    p.leye_pose = eye.slice(1, 0, 3).clone();
    p.reye_pose = eye.slice(1, 3, 6).clone();
  }
  // AMASS hands are absolute; our params are relative to the model's hand mean.
  const torch::Tensor ml = model.hands_mean_l().to(torch::kCPU, torch::kFloat).view({1, 45});
  const torch::Tensor mr = model.hands_mean_r().to(torch::kCPU, torch::kFloat).view({1, 45});
  if (hand.defined()) {
    p.left_hand_pose = (hand.slice(1, 0, 45) - ml).contiguous();
    p.right_hand_pose = (hand.slice(1, 45, 90) - mr).contiguous();
  } else {  // absent: a flat hand (absolute zero)
    p.left_hand_pose = (-ml).expand({T, 45}).contiguous();
    p.right_hand_pose = (-mr).expand({T, 45}).contiguous();
  }
  if (auto it = z.find("betas"); it != z.end()) {
    torch::Tensor b = io::npy_to_tensor(it->second).to(torch::kFloat);
    SPA_CHECK(b.dim() == 1 || (b.dim() == 2 && (b.size(0) == 1 || b.size(0) == T)),
              "{}: key 'betas' has shape {}, expected (nb,), (1, nb) or (T, nb)", path.string(), it->second.shape_str());
    b = b.dim() == 1 ? b.view({1, -1}) : b;
    SPA_CHECK(torch::isfinite(b).all().item<bool>(), "{}: key 'betas' contains NaN or Inf", path.string());
    const int64_t k = std::min<int64_t>(nb, b.size(1));
    p.betas.slice(1, 0, k).copy_(b.slice(1, 0, k).expand({T, k}));
  }
  if (auto it = z.find("expression"); it != z.end()) {
    SPA_CHECK(it->second.shape.size() == 2, "{}: key 'expression' has shape {}, expected (T, ne)", path.string(),
              it->second.shape_str());
    const torch::Tensor e = get_2d(z, "expression", it->second.shape[1], T, path);
    const int64_t k = std::min<int64_t>(ne, e.size(1));
    p.expression.slice(1, 0, k).copy_(e.slice(1, 0, k));
  }
  change_world(p, zup_to_yup(), pelvis_rest(model, p.betas.slice(0, 0, 1)));
  return p;
}

std::vector<body::SmplxParams> read_amass_npz(const fs::path& path, const body::SmplxModel& model) {
  const body::SmplxParams all = read_amass_sequence(path, model);
  std::vector<body::SmplxParams> out;
  for (int64_t t = 0; t < all.batch(); ++t) {
    body::SmplxParams p = all.index(t);
    for (auto& [name, tensor] : p.fields()) *tensor = tensor->clone();  // own storage per frame
    out.push_back(std::move(p));
  }
  return out;
}

void write_amass_npz(const fs::path& path, const body::SmplxParams& params, const body::SmplxModel& model, double fps) {
  torch::NoGradGuard no_grad;
  body::SmplxParams p = params.to(torch::kCPU);
  for (auto& [name, tensor] : p.fields()) *tensor = tensor->to(torch::kFloat).contiguous().clone();
  const int64_t T = p.batch();
  SPA_CHECK(T > 0, "write_amass_npz {}: empty batch", path.string());
  SPA_CHECK(p.left_hand_pose.size(1) == 45 && p.right_hand_pose.size(1) == 45,
            "write_amass_npz {}: hand poses must be full 45-d (got {} and {})", path.string(), p.left_hand_pose.size(1),
            p.right_hand_pose.size(1));
  change_world(p, zup_to_yup().t(), pelvis_rest(model, p.betas.slice(0, 0, 1)));
  const torch::Tensor hand = torch::cat({p.left_hand_pose + model.hands_mean_l().to(torch::kCPU, torch::kFloat).view({1, 45}),
                                         p.right_hand_pose + model.hands_mean_r().to(torch::kCPU, torch::kFloat).view({1, 45})},
                                        1);
  const torch::Tensor eye = torch::cat({p.leye_pose, p.reye_pose}, 1);
  io::NpzMap z;
  z["trans"] = io::tensor_to_npy(p.transl);
  z["root_orient"] = io::tensor_to_npy(p.global_orient);
  z["pose_body"] = io::tensor_to_npy(p.body_pose);
  z["pose_hand"] = io::tensor_to_npy(hand);
  z["pose_jaw"] = io::tensor_to_npy(p.jaw_pose);
  z["pose_eye"] = io::tensor_to_npy(eye);
  z["poses"] = io::tensor_to_npy(torch::cat({p.global_orient, p.body_pose, p.jaw_pose, eye, hand}, 1).contiguous());
  z["betas"] = io::tensor_to_npy(p.betas[0].contiguous());
  z["expression"] = io::tensor_to_npy(p.expression);
  const double rate = fps;
  z["mocap_frame_rate"] = io::make_npy<double>({}, &rate);
  const int64_t num_betas = p.betas.size(1);
  z["num_betas"] = io::make_npy<int64_t>({}, &num_betas);
  io::write_npz(path, z);
}

ScanFrame body_model_frame(const body::SmplxParams& params, const body::SmplxModel& model, const std::string& take,
                           const std::string& frame_id) {
  torch::NoGradGuard no_grad;
  SPA_CHECK(params.batch() == 1, "body_model_frame: expected B = 1 params, got {}", params.batch());
  ScanFrame fr;
  fr.take = take;
  fr.frame_id = frame_id;
  fr.params = params;
  fr.scan.vertices = to_matx3f(model.forward(params.to(model.device())).vertices[0]);
  fr.scan.faces = to_matx3i(model.faces());
  fr.scan.normals = per_vertex_normals(fr.scan.vertices, fr.scan.faces);
  return fr;
}

}  // namespace spa::data
