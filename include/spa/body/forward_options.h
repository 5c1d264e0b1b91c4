// Options of the SMPL-X forward pass, shared by SmplxModel (LibTorch) and SmplxEigen.
#pragma once

namespace spa::body {

struct SmplxForwardOptions {
  bool pose_correctives = true;  // posedirs (docs/METHOD.md section 12, step 5)
  bool flat_hand_mean = false;   // true: hand poses are absolute, hands_mean is not added
  int num_pca_comps = 0;         // 0 = full 45-d hand poses; else nh PCA coefficients per hand
};

}  // namespace spa::body
