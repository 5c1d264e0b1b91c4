// How far a loose garment follows the limbs beneath it, fitted to the training scans (issue #21
// section 2). harmonic_skinning gives a skirt's hem the weights of the waist it hangs from; the
// diffused weights give it those of the thighs beside it. Cloth does some of each (the legs push
// it), and how much depends on the cut, which the scans show: a hip swing of 30 degrees moves a
// hem point 40 cm below the joint by 20 cm at full coupling. The blend
// (1 - beta) harmonic + beta diffused poses linearly in beta (LBS is linear in its weights), so
// each frame's two posings are computed once and every beta of a grid is scored by the garment
// points' mean distance to that frame's scan, capped so that holes and debris do not decide.
// Shapes: G garment points, J joints.
#pragma once
#include <torch/torch.h>

#include <vector>

#include "spa/core/mesh.h"

namespace spa::train {

struct GarmentCoupling {
  double beta = 0;                  // the fitted blend, in [0, 1]
  std::vector<double> betas;        // the grid scored
  std::vector<double> distance_mm;  // mean capped distance of the posed garment points to the scans, per beta
};

// positions [G,3] (template space), harmonic and diffused [G,J] rows summing to 1, bones: per frame
// [J,4,4] template-to-frame transforms (A_frame A_template^-1), scans: per frame, in the same pose
// space (translation removed), at least one face each. grid >= 2 values from 0 to 1; cap (m) > 0.
GarmentCoupling fit_garment_coupling(const torch::Tensor& positions, const torch::Tensor& harmonic,
                                     const torch::Tensor& diffused, const std::vector<torch::Tensor>& bones,
                                     const std::vector<const Mesh*>& scans, int grid = 21, double cap = 0.05);

}  // namespace spa::train
