// spa.BodyModel's state, shared with the bindings that take a model (Avatar.load, train).
#pragma once
#include "convert.h"
#include "spa/body/smplx_model.h"
#include "spa/core/fs.h"

namespace spa::python {

struct BodyModel {
  BodyModel(const fs::path& path, int64_t num_betas, int64_t num_expression_coeffs, bool use_pca, int num_pca_comps,
            bool flat_hand_mean, int64_t batch_size);
  // Widths of forward()'s default (missing) parameters and of its hand poses.
  ParamWidths widths() const;
  // Bytes forward() allocates per row of the batch (an estimate for require_memory).
  double forward_bytes_per_row() const;

  fs::path path;
  body::SmplxModel model;
  int64_t num_betas, num_expression_coeffs;
  bool use_pca;
  int num_pca_comps;
  bool flat_hand_mean;
  int64_t batch_size;
};

}  // namespace spa::python
