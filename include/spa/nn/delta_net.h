// DeltaNet f_d (docs/METHOD.md section 3): pose-dependent offset and normal rotation of each template
// point. The condition (body pose 63 / pi, expression 10) goes through a linear encoder to 16
// dims and is concatenated at layers 0 and 4; 8 x 512 hidden layers with the encoded input
// skipped into layer 4. ~1.86 M parameters at the defaults. Letters: B batch, N points, C condition,
// J bones, P = 21 posed body joints.
#pragma once
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <string>
#include <vector>

#include "spa/core/json.h"
#include "spa/nn/mlp.h"

namespace spa::nn {

struct DeltaNetOptions {
  int width = 512;
  int depth = 8;
  double input_scale = 5.0;
  int frequencies = 4;
  std::vector<int> skip_layers{4};
  std::vector<int> cond_layers{0, 4};
  int cond_in_dim = 73;  // body pose (63, divided by pi) + expression (10); 0 = unconditioned
  int cond_dim = 16;     // encoded condition width
  bool weight_norm = true;
  // "axis_angle" ((ref), default) or "euler" (the paper's wording): how the caller reads `rotation`.
  std::string rotation = "axis_angle";
  // Multiplies the output layer's initial gain and bias. 1 = PyTorch's default init (ref), whose
  // offsets start at ~0.1-0.3 m and take hundreds of steps to shrink; the short CPU presets use
  // 0.01 so that geometry training starts at the plain skinning of the template.
  double output_init_scale = 1.0;
  // Which joints' rotations each point sees. "global" (ref): the whole body pose, the same code for
  // every point. "skinning" (after SCANimate's pose attention): a point sees only the joints of
  // its own bones and their neighbours in the tree (skinning_pose_attention), so that with a few
  // dozen training frames a fold cannot latch onto a joint that merely moved with the knee.
  // Measured at the cpu preset on two subjects: NC unchanged (docs/BENCHMARKS.md "Hands").
  std::string pose_attention = "global";

  // Missing keys keep the defaults; unknown keys and wrong types throw, naming the key.
  static DeltaNetOptions from_json(const Json& j);
  static DeltaNetOptions from_json(const Json& j, const DeltaNetOptions& defaults);
  Json to_json() const;
  MlpOptions mlp_options() const;
};

struct DeltaOutput {
  torch::Tensor offset;    // [B,N,3]
  torch::Tensor rotation;  // [B,N,3] (axis-angle by default) applied to the normals
};

// Per-point weights of the P body joints (1..P) in the condition, from skinning weights [...,J] and
// the model's parent table: each bone stands for its nearest ancestor among joints 0..P (a finger
// for the wrist, the jaw for the head), and a_j = min(1, sum of the weights of the bones standing
// for j, for j's parent or for a child of j). A point on the left shin sees the hip, the knee and
// the ankle; one on a finger the elbow and the wrist. Returns [...,P].
torch::Tensor skinning_pose_attention(const torch::Tensor& weights, const std::vector<int>& parents, int num_pose_joints = 21);

// Condition of DeltaNet from SMPL-X parameters: [body_pose / pi, expression] -> [B,63+ne].
torch::Tensor delta_condition(const torch::Tensor& body_pose /*[B,63]*/, const torch::Tensor& expression /*[B,ne]*/);

class DeltaNetImpl : public torch::nn::Module {
 public:
  explicit DeltaNetImpl(const DeltaNetOptions& options = {});
  // x [B,N,3] template points, cond [B,cond_in_dim] (undefined when cond_in_dim = 0); attention
  // [N,P] or [B,N,P] from skinning_pose_attention, required with pose_attention "skinning": joint
  // j's three pose entries of the condition are scaled by a_j for each point (the expression is not).
  DeltaOutput forward(const torch::Tensor& x, const torch::Tensor& cond = {}, const torch::Tensor& attention = {});
  const DeltaNetOptions& options() const { return options_; }

 private:
  DeltaNetOptions options_;
  torch::nn::Linear cond_encoder_{nullptr};
  Mlp mlp_{nullptr};
};
TORCH_MODULE(DeltaNet);

}  // namespace spa::nn
