// Semantic points (docs/METHOD.md section 6, paper section 3.3): N fixed (face, barycentric) samples
// on the body model's mesh with the part label of their face. The pairs depend only on the body
// model and the seed (faces are drawn by their area on the rest template, not on a subject's
// posed mesh), so every avatar trained with the same model shares one index order and one label
// per index: the property that composition (part swaps) relies on.
// Letters: N samples, V vertices, F faces.
#pragma once
#include <torch/torch.h>

#include <vector>

#include "spa/body/smplx_model.h"

namespace spa::avatar {

struct SemanticSampleOptions {
  int64_t n = 51200;
  uint64_t seed = 0;
  bool exclude_eyeballs = true;  // eyeballs sit inside the head; scans never show them
  // [F] area multipliers (part-aware point budgets, e.g. denser hands); empty = uniform by area,
  // the paper's sampling. The pairs still depend only on the model, the seed and these weights.
  std::vector<float> face_weights;
};

struct SemanticSamples {
  torch::Tensor face_ids;      // [N] int64
  torch::Tensor barycentrics;  // [N,3] float32, rows sum to 1
  torch::Tensor labels;        // [N] int64 part id (body/parts.h)
  torch::Tensor positions;     // [N,3] the samples on `vertices`
};

// Part of every face [F]: the majority of its three vertices' parts (ties: the first vertex's).
std::vector<int> face_parts(const body::SmplxModel& model);

// Draws the samples and places them on `vertices` [V,3] (e.g. the body in the template pose).
SemanticSamples semantic_samples(const body::SmplxModel& model, const torch::Tensor& vertices,
                                 const SemanticSampleOptions& options = {});

// Positions of fixed (face, barycentric) pairs on another vertex set [V,3] -> [N,3].
torch::Tensor place_samples(const torch::Tensor& faces, const torch::Tensor& vertices, const torch::Tensor& face_ids,
                            const torch::Tensor& barycentrics);

}  // namespace spa::avatar
