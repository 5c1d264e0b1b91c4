// Ground-truth surfaces for testing and benchmarking the meshers before real scans exist:
// analytic shapes (exact distance available) and a human-like mannequin built from round cones
// (fingers 1.5 cm thick, 5 mm apart). The comparison of meshes is geometry::compare_surfaces.
// Shapes: N points, V vertices, F faces.
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::synth {

// A primitive of a signed distance field. RoundCone: from a (radius ra) to b (radius rb), a
// sphere when a == b. Torus: centre a, axis y, major ra, minor rb. RoundBox: centre a, half
// extents b, edge radius ra.
struct SdfPrimitive {
  enum Kind { RoundCone, Torus, RoundBox };
  Kind kind = RoundCone;
  Eigen::Vector3f a = Eigen::Vector3f::Zero(), b = Eigen::Vector3f::Zero();
  float ra = 0, rb = 0;
  float blend = 0;  // smooth-union radius with what came before (0 = hard union)
  float distance(const Eigen::Vector3f& p) const;
};

struct AnalyticShape {
  std::string name;
  std::vector<SdfPrimitive> parts;
  float distance(const Eigen::Vector3f& p) const;  // signed, negative inside (blends included)
  Eigen::AlignedBox3f box() const;                  // of the primitives, blends not included
};

// "sphere" (r 0.5), "torus" (0.5, 0.2), "two_spheres" (r 0.3, 2 cm apart), "mannequin" (1.75 m).
AnalyticShape make_analytic_shape(const std::string& name);

// Closed mesh of the shape's zero level set by marching cubes at voxel h (metres).
Mesh mesh_analytic_shape(const AnalyticShape& shape, double h);

// n points [n,3] sampled by area on a triangle mesh, with their face normals [n,3]; deterministic
// in seed (geometry::sample_surface, stream Mt64StdReal: the mesh benchmarks' inputs).
void sample_mesh_surface(const Mesh& mesh, int64_t n, uint64_t seed, MatX3f* points, MatX3f* normals);

}  // namespace spa::synth
