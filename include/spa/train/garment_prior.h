// Avatar points for garments far from the body (issue #21 section 2). The paper's avatar points
// are body-model samples pulled onto the template scan, so a skirt between the legs gets the few
// points the thighs can spare, and LBSNet, regularised only at body vertices, lets each strip
// follow one thigh: the skirt tears as the legs move. Following the "point budget by region" of
// X-Avatar and SkiRT's coarse garment template, the template scan's surface farther than
// `distance` from the body gets its own points, at the body's point density, seeded on the scan;
// their skinning target is the body's weights diffused outwards (a Gaussian over body vertices
// whose width grows with the distance, so a point between the legs blends both thighs instead of
// picking one) where the garment meets the body, carried along the garment from there to the
// rest (harmonic skinning: a hem follows the waist it hangs from as much as the thighs beside
// it), and their label the part those weights give (parts.h's rule).
// Shapes: F scan faces, G garment points, V body vertices, J joints.
#pragma once
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::train {

struct GarmentOptions {
  double density = 1.0;    // garment points per area, relative to the body's (0 = no garment points)
  double distance = 0.02;  // metres from the body beyond which the scan counts as garment
  double sigma = 0.06;     // smallest width (std, metres) of the skinning diffusion; grows with the distance
  double min_area = 0.002; // m^2: smaller far pieces (capture debris, fins) get no points
  // "diffused": every garment point takes diffuse_skinning's weights (a skirt's hem those of the
  // thighs it hangs by). "harmonic": only the points at most distance + anchor_band from the
  // body (where the garment meets it: a skirt's waistband, where it touches a thigh) take them;
  // the rest interpolate them along the garment (harmonic_skinning), so a hem blends the waist
  // it hangs from with the limbs it touches. ("fitted", a TrainOptions value, builds "harmonic"
  // here; the trainer then fits the weights to its scans: garment_skinning_fit.h.)
  std::string skinning = "harmonic";
  double anchor_band = 0.01;  // metres
};

struct GarmentPrior {
  std::vector<uint8_t> far_face;  // [F] 1 where a template-scan face is garment
  torch::Tensor positions;        // [G,3] points on the garment (template space)
  torch::Tensor normals;          // [G,3] unit normal of the scan face each point lies on
  torch::Tensor weights;          // [G,J] skinning weights, diffused or harmonic (rows sum to 1)
  // harmonic only: the two skinnings couple_garment blends (weights is harmonic until then)
  torch::Tensor harmonic, diffused;  // [G,J]
  torch::Tensor labels;           // [G] int64 part ids
  double far_area = 0, body_area = 0;  // m^2
  int64_t interpolated = 0;            // points whose weights harmonic skinning interpolated
  int64_t size() const { return positions.defined() ? positions.size(0) : 0; }
};

// Body weights [V,J] diffused to `points` [N,3] whose distance to the body surface is `distance`
// [N]: w(p) = sum_v g(|p - v|) w_v / sum_v g, g Gaussian with std max(sigma, distance(p)).
MatXf diffuse_skinning(const MatX3f& points, const VecXf& distance, const MatX3f& body_vertices,
                       const MatXf& body_weights, double sigma);

// The symmetric k-nearest-neighbour graph of a point cloud (an edge when either point is among the
// other's k nearest), without edges longer than twice the median k-th neighbour distance: adjacency
// lists, sorted. The graph along which garment weights are interpolated and smoothed.
std::vector<std::vector<int64_t>> garment_graph(const MatX3f& points, int k);

// Weights [N,J] interpolated along a point cloud's surface: `anchor` points keep their row of
// `weights`; the others take the harmonic interpolation of the anchors' over the symmetric k-
// nearest-neighbour graph (unit edge weights, none longer than twice the median k-th neighbour
// distance; every row a mean of its neighbours'; Pinocchio's and bounded biharmonic skinning's
// idea, on a graph). Rows stay convex combinations of anchor
// rows (sum 1, >= 0). A connected piece without an anchor keeps its input rows. Returns the count
// of interpolated points through `interpolated` when given.
MatXf harmonic_skinning(const MatX3f& points, const MatXf& weights, const std::vector<uint8_t>& anchor, int k,
                        int64_t* interpolated = nullptr);

// The garment of `scan` (template space) around the body (vertices [V,3], faces, weights [V,J],
// all in the same space). body_points: the avatar's body samples, which set the density.
// Deterministic under `seed`; an empty prior when nothing is far enough or density is 0.
GarmentPrior garment_prior(const Mesh& scan, const MatX3f& body_vertices, const MatX3i& body_faces,
                           const MatXf& body_weights, int64_t body_points, const GarmentOptions& options,
                           uint64_t seed);

// Harmonic priors: weights = (1 - beta) harmonic + beta diffused (garment_coupling.h fits beta),
// labels recomputed from them. beta in [0, 1].
void couple_garment(GarmentPrior& garment, double beta);

// Replaces the garment's skinning target (weights [G,J], rows summing to 1) and recomputes its labels.
void set_garment_weights(GarmentPrior& garment, const torch::Tensor& weights);

// Body faces [F_body] hidden under a loose garment: their centroid (template space) is farther than
// `distance` from the template scan, so the scan shows the garment, not them (thighs under a
// skirt, the scalp under a bun; also the middle of soles a capture left open). Body points there
// have no surface to match and, pulled onto the garment's inner wall, fill it with loose pieces.
// With min_visible_area > 0 (0 keeps the distance rule alone) two clean-ups follow:
// - an opening of the visible faces by kHiddenOpeningRings face rings hides visible strips and
//   necks inside the hidden part: on the skirt subject, thigh faces 24-29 mm from the skirt
//   whose points posed as 3-6 loose bits beside the leg (docs/BENCHMARKS.md "Stray pieces");
// - vertex-connected islands of visible faces under min_visible_area m^2 are hidden (separate
//   body-model components that small count: the synthetic model's eyeballs, 0.0017 m^2 each).
constexpr int kHiddenOpeningRings = 2;
std::vector<uint8_t> hidden_body_faces(const Mesh& scan, const MatX3f& body_vertices, const MatX3i& body_faces,
                                       double distance, double min_visible_area = 0);

}  // namespace spa::train
