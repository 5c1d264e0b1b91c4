// Exact closest points on a triangle mesh: Embree's BVH point queries (rtcPointQuery) with an
// exact point-triangle distance in the callback (Ericson, Real-Time Collision Detection 5.1.5).
#pragma once
#include <Eigen/Core>
#include <cstdint>

#include "spa/core/types.h"
#include "spa/geometry/embree_scene.h"

namespace spa::geometry {

struct ClosestPoint {
  Eigen::Vector3f point;  // closest point on the surface
  int64_t face = -1;      // triangle that holds it
  float distance = 0;     // Euclidean (not squared)
};

// Closest point to p on triangle (a, b, c) (degenerate triangles included).
Eigen::Vector3f closest_point_on_triangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                          const Eigen::Vector3f& c);

class ClosestPointQuery {
 public:
  // vertices [V,3], faces [F,3] with F >= 1; both are copied (the query owns its data).
  ClosestPointQuery(const MatX3f& vertices, const MatX3i& faces);
  ClosestPoint query(const Eigen::Vector3f& p) const;  // thread-safe
  // queries [N,3] -> one result per row, multi-threaded.
  std::vector<ClosestPoint> query_all(const MatX3f& queries) const;
  const MatX3f& vertices() const { return vertices_; }
  const MatX3i& faces() const { return faces_; }

 private:
  MatX3f vertices_;
  MatX3i faces_;
  EmbreeScene scene_;
};

}  // namespace spa::geometry
