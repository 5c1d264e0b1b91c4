// Points for the mesher where posing stretched the avatar's point set open (beyond the paper).
// Letters: N points, J bones, E edges.
//
// The mesher picks its voxel from the points' overall spacing. A skirt spanning both thighs in a
// crouch is stretched to twice its rest width, so its points there are twice as far apart as
// anywhere else and the surface between them goes lacy (issue #21: 14-38 pieces a frame). Points
// that were neighbours at rest know it: an edge of the rest k-NN graph whose posed length grew
// past `stretch` times its rest length (and past `min_gap` spacings) gets points along it,
// positions, normals and colours interpolated between its posed ends. Only edges that lie on one
// sheet get them: rest and posed normals agreeing, the edge tangent to both ends. Edges whose ends
// follow different bones (two fingers, arm and torso) are articulations, not stretches: their
// skinning weights differ by more than `max_weight_change` (L1), and they are left open.
#pragma once
#include <cstdint>
#include <vector>

#include "spa/core/types.h"

namespace spa::pipeline {

struct PosedComposite;  // composite_avatar.h

struct StretchFillOptions {
  bool enabled = true;
  int neighbours = 8;               // k of the rest graph
  double stretch = 1.5;             // posed / rest length above which an edge is filled ...
  double min_gap = 1.5;             // ... if also longer than this many median rest spacings
  double max_rest_length = 3.0;     // rest edges longer than this many spacings are not neighbours
  double max_weight_change = 0.5;   // L1 between the ends' skinning weights
  double min_normal_dot = 0.5;      // the ends' normals agree (rest and posed)
  double max_edge_normal_cos = 0.5; // |n . edge| / |edge| at both ends (the edge lies on the sheet)
  int max_points_per_edge = 4;
};

// The rest k-NN graph: each undirected edge once, with its rest length. Letters as above.
struct StretchGraph {
  std::vector<int32_t> a, b;       // [E] ends, a < b
  std::vector<float> rest_length;  // [E] metres
  double spacing = 0;              // median distance at rest to the nearest neighbour facing the same way, metres
};

// rest, rest_normals: [N,3] template-space positions (before DeltaNet) and unit normals.
StretchGraph stretch_graph(const MatX3f& rest, const MatX3f& rest_normals, const StretchFillOptions& options);

struct StretchFillStats {
  int64_t stretched_edges = 0;  // edges that got points
  int64_t added_points = 0;
};

// Appends the fill points to posed (its points, normals, colours and labels; colours only when
// posed has them). weights: [N,J] each posed point's skinning weights. Throws spa::Error on
// mismatched sizes.
StretchFillStats fill_stretched_gaps(const StretchGraph& graph, const MatXf& weights,
                                     const StretchFillOptions& options, PosedComposite* posed);

}  // namespace spa::pipeline
