// Moves mesh vertices onto the surface the oriented points describe: at each vertex, an algebraic
// sphere is fitted to the k nearest points and their normals with Gaussian weights (APSS,
// Guennebaud & Gross 2007, closed form) and the vertex moves onto it. Planes and spheres are
// reproduced exactly; a plane-distance average (IMLS) drifts outward by ~r^2 / 2R on a part of
// radius R, which on fingers is several millimetres.
//
// Why: an unscreened Poisson solve (our spectral mesher) smooths a sparse point set (posed avatars
// carry ~16k points, spacing ~8 mm) and its level set drifts off the points on curved parts;
// screened Poisson (Kazhdan 2013) pulls the surface back through them. Projecting the extracted
// vertices does the same job after the fact, for ~10 neighbour lookups per vertex
// (docs/BENCHMARKS.md "mesh": avatar-point CD, before / after).
#pragma once
#include <cstdint>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::mesh {

struct PointProjectionOptions {
  double radius = 0;              // Gaussian std of the weights, metres (> 0)
  int neighbours = 10;            // k nearest points per vertex
  double max_move = 0;            // clamp each vertex displacement to this length, metres (> 0)
  float normal_agreement = 0.3f;  // ignore points whose normal makes a cosine below this with the
                                  // vertex normal: the facing side of a nearby finger or fold
};

struct PointProjectionStats {
  double mean_move = 0;  // mean vertex displacement, metres
  int64_t clamped = 0;   // vertices whose displacement hit max_move
  int64_t unsupported = 0;  // vertices left in place: no agreeing point among the neighbours
};

// points / normals [N,3] as given to reconstruct_surface; m must carry per-vertex normals
// (m->normals, [V,3]). Vertex positions change, faces do not (normals are not recomputed).
PointProjectionStats project_to_points(const MatX3f& points, const MatX3f& normals,
                                       const PointProjectionOptions& options, Mesh* m);

}  // namespace spa::mesh
