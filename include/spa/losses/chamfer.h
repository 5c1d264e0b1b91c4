// Chamfer distance with Kaolin's semantics (docs/METHOD.md sections 4 and 13): squared
// nearest-neighbour distance, mean per direction, the direction weights applied after the means,
// both directions summed (not halved), one value per batch item. Nearest neighbours come from the
// KD-tree without gradient; the loss is ordinary tensor ops on the gathered points, so gradients
// reach both clouds through the NN index. Letters: B batch, N points of p1, M points of p2.
#pragma once
#include <torch/types.h>

namespace spa::losses {

// p1 [B,N,3], p2 [B,M,3] -> [B] = w1 * mean_i |p1_i - NN_p2(p1_i)|^2 + w2 * mean_j |p2_j - NN_p1(p2_j)|^2.
torch::Tensor chamfer_distance(const torch::Tensor& p1, const torch::Tensor& p2, double w1 = 1, double w2 = 1);

// Per-point weights, for the (ref) per-region weights of the scan points (docs/METHOD.md section 4).
struct ChamferOptions {
  double w1 = 1, w2 = 1;     // direction weights (after the means)
  torch::Tensor weights1;    // [B,N] optional: weight of each p1->p2 term
  torch::Tensor weights2;    // [B,M] optional: weight of each p2->p1 term
  // When true and weights2 is given but weights1 is not, each p1->p2 term takes the weight of
  // its nearest p2 point: "weighted per target point region" with p2 the target scan.
  bool target_weights_both_directions = true;
  // [B,N] optional: multiplies each p1->p2 term after the weights (0 drops a point with no
  // partner in p2, e.g. an avatar point over a scan's hole; the mean still divides by N).
  torch::Tensor mask1;
};

// The nearest-neighbour pairs behind a Chamfer value (for callers that reuse them).
struct ChamferResult {
  torch::Tensor loss;   // [B]
  torch::Tensor idx12;  // [B,N] int64: nearest p2 point of every p1 point
  torch::Tensor idx21;  // [B,M] int64: nearest p1 point of every p2 point
};

ChamferResult chamfer_distance(const torch::Tensor& p1, const torch::Tensor& p2, const ChamferOptions& options);

// Brute-force reference (all pairs, chunked; O(N M)): same value as chamfer_distance. For tests
// and the benchmark only.
torch::Tensor chamfer_distance_brute_force(const torch::Tensor& p1, const torch::Tensor& p2, double w1 = 1,
                                           double w2 = 1);

}  // namespace spa::losses
