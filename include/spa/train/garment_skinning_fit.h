// A loose garment's skinning weights fitted to the training scans, point by point (issue #21
// section 2). Harmonic or diffused weights are guesses from the body: how far each part of a skirt
// follows each thigh depends on its cut, and a guess that is off by 0.2 of a hip's weight puts a
// hem 40 cm below the hip 4 cm off at 30 degrees of flexion, more in a crouch beyond every
// training pose. LBS is linear in its weights, so with the bones known (the fits'
// template-to-frame transforms), fitting the weights to posed scans is a linear least-squares
// problem once correspondences are fixed (James and Twigg's skinning mesh animations, SSDR, with
// the bones given). Iterated as in ICP: pose with the current weights, take each point's closest
// scan point (closer than a cap, its face facing the same way: the other wall of a thin skirt
// does not count), solve, repeat.
//
// Unknowns: per point, the weights of the K bones the start and reach weights use most
// (max_bones), around the start weights w0, in the plane where they keep their sum:
// w = w0 + Z u with Z [K,K-1] an orthonormal basis of the zero-sum vectors. Minimised:
//   sum_i (1/F) sum_f [ (n_if . (p_if(w_i) - y_if))^2 + point_weight |p_if(w_i) - y_if|^2 ]
//   + smooth sum_{edges ij} |u_i - u_j|^2 + prior sum_i |u_i|^2
// (squared metres; smooth in m^2 per unit weight difference between neighbours on garment_graph),
// one sparse SPD solve per iteration; the weights are then clamped at 0 and renormalised.
// Shapes: G garment points, J joints, F frames.
#pragma once
#include <torch/torch.h>

#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::train {

struct GarmentSkinningFitOptions {
  int iterations = 8;         // correspondence rounds (the distance still falls after 4 on a skirt)
  int max_bones = 8;          // K: the bones solved for (the others keep their start weights)
  double smooth = 1e-3;       // m^2 per unit weight difference across a graph edge
  double prior = 1e-6;        // m^2 per unit weight moved from the start
  double point_weight = 0.1;  // point-to-point share beside point-to-plane
  double cap = 0.05;          // m: farther correspondences are holes or debris and do not count
  double min_cos = 0.3;       // the scan face's normal . the posed point's normal, at least
  int k = 8;                  // garment_graph's neighbours
};

struct GarmentSkinningFit {
  MatXf weights;                    // [G,J] rows summing to 1, >= 0
  std::vector<int> bones;           // the K bones solved for
  std::vector<double> distance_mm;  // mean capped distance of the LBS-posed points to the scans:
                                    // at the start weights, then after each iteration
  double matched = 0;               // share of point-frame pairs with a correspondence, last round
};

// positions, normals [G,3] (template space), start and reach [G,J] (rows summing to 1; bones are
// chosen by the mass of max(start, reach)), bones: per frame [J,4,4] template-to-frame
// transforms, scans: per frame in the same space, at least one face each.
GarmentSkinningFit fit_garment_skinning(const MatX3f& positions, const MatX3f& normals, const MatXf& start,
                                        const MatXf& reach, const std::vector<torch::Tensor>& bones,
                                        const std::vector<const Mesh*>& scans,
                                        const GarmentSkinningFitOptions& options = {});

}  // namespace spa::train
