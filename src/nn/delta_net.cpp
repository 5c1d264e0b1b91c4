#include "spa/nn/delta_net.h"

#include <torch/nn/functional/linear.h>

#include <cmath>

#include "spa/core/error.h"

namespace spa::nn {

namespace {
constexpr int kPoseJoints = 21;  // body_pose's joints (1..21) at the head of the condition
}  // namespace

// The options' JSON keys (core/json.h SPA_JSON_*).
#define SPA_DELTA_NET_FIELDS(X)                                                                \
  X(width) X(depth) X(input_scale) X(frequencies) X(skip_layers) X(cond_layers) X(cond_in_dim) \
  X(cond_dim) X(weight_norm) X(rotation) X(output_init_scale) X(pose_attention)

DeltaNetOptions DeltaNetOptions::from_json(const Json& j) { return from_json(j, DeltaNetOptions{}); }

DeltaNetOptions DeltaNetOptions::from_json(const Json& j, const DeltaNetOptions& d) {
  check_json_keys(j, SPA_JSON_KEYS(SPA_DELTA_NET_FIELDS), "delta_net options");
  DeltaNetOptions o = d;
  SPA_JSON_READ(SPA_DELTA_NET_FIELDS, j, o, "delta_net options");
  SPA_CHECK(o.output_init_scale > 0, "delta_net options: key 'output_init_scale' must be > 0, got {}", o.output_init_scale);
  SPA_CHECK(o.rotation == "axis_angle" || o.rotation == "euler",
            "delta_net options: key 'rotation' must be \"axis_angle\" or \"euler\", got \"{}\"", o.rotation);
  SPA_CHECK(o.pose_attention == "global" || o.pose_attention == "skinning",
            "delta_net options: key 'pose_attention' must be \"global\" or \"skinning\", got \"{}\"", o.pose_attention);
  SPA_CHECK(o.pose_attention == "global" || o.cond_in_dim >= 3 * kPoseJoints,
            "delta_net options: pose_attention \"skinning\" needs the body pose in the condition (cond_in_dim >= {}), "
            "got cond_in_dim {}", 3 * kPoseJoints, o.cond_in_dim);
  return o;
}

Json DeltaNetOptions::to_json() const {
  Json j = Json::object();
  SPA_JSON_WRITE(SPA_DELTA_NET_FIELDS, *this, j);
  return j;
}

MlpOptions DeltaNetOptions::mlp_options() const {
  MlpOptions m;
  m.in_dim = 3;
  m.out_dim = 6;  // offset (3) + rotation (3)
  m.width = width;
  m.depth = depth;
  m.input_scale = input_scale;
  m.frequencies = frequencies;
  m.skip_layers = skip_layers;
  m.weight_norm = weight_norm;
  if (cond_in_dim > 0) {
    m.cond_layers = cond_layers;
    m.cond_dim = cond_dim;
  }
  return m;
}

torch::Tensor delta_condition(const torch::Tensor& body_pose, const torch::Tensor& expression) {
  SPA_CHECK(body_pose.dim() == 2 && body_pose.size(1) == 63, "delta_condition: body_pose must be [B,63], got {}",
            c10::str(body_pose.sizes()));
  SPA_CHECK(expression.dim() == 2 && expression.size(0) == body_pose.size(0),
            "delta_condition: expression must be [B,ne] with B = {}, got {}", body_pose.size(0), c10::str(expression.sizes()));
  return torch::cat({body_pose / M_PI, expression.to(body_pose.dtype())}, 1);  // (ref): pose / pi
}

torch::Tensor skinning_pose_attention(const torch::Tensor& weights, const std::vector<int>& parents, int num_pose_joints) {
  const int64_t J = static_cast<int64_t>(parents.size());
  SPA_CHECK(weights.dim() >= 1 && weights.size(-1) == J, "skinning_pose_attention: weights must be [...,{}], got {}", J,
            c10::str(weights.sizes()));
  SPA_CHECK(num_pose_joints >= 1 && num_pose_joints < J, "skinning_pose_attention: {} pose joints for {} bones",
            num_pose_joints, J);
  // [J,P] neighbourhood matrix. Bone k first stands for its nearest ancestor among the body
  // joints 0..P (fingers for the wrist, jaw and eyes for the head), whose rotations are in the
  // condition; it then counts for pose joint j when that joint is j, j's parent or a child of j.
  auto M = torch::zeros({J, num_pose_joints}, torch::kFloat32);
  auto acc = M.accessor<float, 2>();
  auto parent = [&](int64_t k) { return parents[static_cast<size_t>(k)]; };
  for (int64_t k = 0; k < J; ++k) {
    int64_t a = k;
    while (a > num_pose_joints) a = parent(a);
    SPA_CHECK(a >= 0, "skinning_pose_attention: bone {} has no ancestor among the first {} joints", k, num_pose_joints + 1);
    for (int64_t j = 1; j <= num_pose_joints; ++j)
      if (a == j || parent(a) == j || parent(j) == a) acc[k][j - 1] = 1;
  }
  return torch::matmul(weights, M.to(weights.options())).clamp_max(1.0);
}

DeltaNetImpl::DeltaNetImpl(const DeltaNetOptions& o) : options_(o) {
  if (o.cond_in_dim > 0) {
    SPA_CHECK(o.cond_dim > 0, "DeltaNet: cond_dim must be > 0 when cond_in_dim = {}", o.cond_in_dim);
    cond_encoder_ = register_module("cond_encoder", torch::nn::Linear(o.cond_in_dim, o.cond_dim));
  }
  mlp_ = register_module("mlp", Mlp(o.mlp_options()));
  if (o.output_init_scale != 1.0) {
    // The output layer is the last "linK" module; its gain (weight norm) or weight, and its bias.
    const std::string last = "lin" + std::to_string(o.depth) + ".";
    torch::NoGradGuard no_grad;
    int scaled = 0;
    for (auto& kv : mlp_->named_parameters()) {
      const std::string& name = kv.key();
      if (name.rfind(last, 0) != 0 || name == last + "weight_v") continue;
      kv.value().mul_(o.output_init_scale);
      ++scaled;
    }
    SPA_CHECK(scaled >= 2, "DeltaNet: output layer '{}' not found (internal)", last);
  }
}

DeltaOutput DeltaNetImpl::forward(const torch::Tensor& x, const torch::Tensor& cond, const torch::Tensor& attention) {
  SPA_CHECK(x.dim() == 3 && x.size(2) == 3, "DeltaNet: x must be [B,N,3], got {}", c10::str(x.sizes()));
  torch::Tensor c;
  if (options_.cond_in_dim > 0) {
    SPA_CHECK(cond.defined() && cond.dim() == 2 && cond.size(0) == x.size(0) && cond.size(1) == options_.cond_in_dim,
              "DeltaNet: cond must be [B,{}] = [{},{}], got {}", options_.cond_in_dim, x.size(0), options_.cond_in_dim,
              cond.defined() ? c10::str(cond.sizes()) : std::string("undefined"));
    if (options_.pose_attention == "global") {
      c = cond_encoder_->forward(cond);  // [B,16]
    } else {
      const int64_t B = x.size(0), N = x.size(1), P = kPoseJoints;
      SPA_CHECK(attention.defined() && (attention.dim() == 2 || attention.dim() == 3) &&
                    attention.size(-2) == N && attention.size(-1) == P &&
                    (attention.dim() == 2 || attention.size(0) == B),
                "DeltaNet: pose_attention \"skinning\" needs attention [{},{}] or [{},{},{}], got {}", N, P, B, N, P,
                attention.defined() ? c10::str(attention.sizes()) : std::string("undefined"));
      // The encoder applied to [a_j * pose_j, expression] per point, without forming the [B,N,C]
      // input: per-joint projections [B,P,cond_dim], mixed by each point's attention.
      const auto& W = cond_encoder_->weight;  // [cond_dim, C]
      const auto Wp = W.narrow(1, 0, 3 * P).reshape({W.size(0), P, 3});
      const auto pose = cond.narrow(1, 0, 3 * P).reshape({B, P, 3});
      const auto per_joint = torch::einsum("ojk,bjk->bjo", {Wp, pose});  // [B,P,cond_dim]
      const auto rest = torch::nn::functional::linear(cond.narrow(1, 3 * P, cond.size(1) - 3 * P),
                                                      W.narrow(1, 3 * P, W.size(1) - 3 * P), cond_encoder_->bias);
      const auto a = attention.dim() == 2 ? attention.unsqueeze(0).expand({B, N, P}) : attention;
      c = torch::matmul(a.to(per_joint.dtype()), per_joint) + rest.unsqueeze(1);  // [B,N,cond_dim]
    }
  }
  auto out = mlp_->forward(x, c);  // [B,N,6]
  return {out.narrow(-1, 0, 3), out.narrow(-1, 3, 3)};
}

}  // namespace spa::nn
