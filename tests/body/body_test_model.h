// A small random but valid, mirror-symmetric SMPL-X model built in memory, for the body tests
// (independent of the synthetic generator). V = 2 x 31 x points_per_joint vertices.
#pragma once
#include <torch/types.h>

#include <cstdint>
#include <vector>

#include "spa/body/smplx_model.h"

namespace spa::test {

struct TestModelOptions {
  uint64_t seed = 1;
  int points_per_joint = 6;      // per owner joint and side (plus 2 regressor anchors)
  int64_t components = 400;      // 400 (v1.1) or 20 (v1.0)
  bool uint32_root = false;      // store the kintree root as 0xFFFFFFFF instead of -1
  bool landmarks = true;
  double posedirs_scale = 0.02;
};

struct TestModel {
  body::SmplxArrays arrays;   // keys as in a model file (float64 floats, int64 indices)
  std::vector<int64_t> mirror;  // [V] vertex i <-> mirror[i] (x negated)
  std::vector<int64_t> expression_vertices;  // vertices with non-zero expression directions
  std::vector<int> owner;  // [V] the joint each vertex was generated around (its dominant weight)
};

TestModel make_test_model(const TestModelOptions& options = {});

// Mirrors params: swaps left/right joints, negates the y and z of every axis-angle and the x of
// transl (docs/METHOD.md section 12, "Conventions"). Hands must be full 45-d.
body::SmplxParams mirror_params(const body::SmplxParams& p);

// Random params (float32, CPU): poses ~ N(0, pose_std), betas/expression ~ N(0, 1).
body::SmplxParams random_params(int64_t B, int64_t nb, int64_t ne, double pose_std, uint64_t seed, int hand_width = 45);

}  // namespace spa::test
