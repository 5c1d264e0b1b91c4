// Points beyond a scan's holes (the partial-scan-aware loss, issue #16). Capture scans have
// holes (soles cut at the floor, faces no camera saw under the arms); an avatar point over a
// hole has no scan surface to match, and pulling it to the nearest scan point crumples it onto
// the hole's rim. ICP's boundary rejection (Turk & Levoy 1994) finds such points: their closest
// surface point lies on the mesh's open boundary (an edge used by exactly one face).
#pragma once
#include <cstdint>
#include <vector>

#include "spa/core/types.h"
#include "spa/geometry/closest_point.h"

namespace spa::geometry {

// One id per distinct vertex position (exact float equality): capture scans duplicate vertices
// along texture seams, which must not count as open edges or split pieces apart.
std::vector<int64_t> weld_by_position(const MatX3f& vertices);

class OpenBoundaryQuery {
 public:
  // vertices [V,3], faces [F,3], F >= 1; edges are compared after weld_by_position.
  OpenBoundaryQuery(const MatX3f& vertices, const MatX3i& faces);
  int64_t open_edges() const { return open_edges_; }
  // [N] 1 where the point's closest surface point lies on an open edge (or an open edge's
  // vertex) and is farther than min_distance (m) from the point; multi-threaded.
  std::vector<char> beyond_boundary(const MatX3f& points, float min_distance) const;

 private:
  bool on_open_boundary(const ClosestPoint& c) const;

  ClosestPointQuery closest_;  // owns the mesh: vertices() and faces() below
  std::vector<uint8_t> open_edge_bits_;  // [F] bit k: edge (corner k, corner k+1) is open
  std::vector<char> open_vertex_;        // [V] on some open edge
  int64_t open_edges_ = 0;
};

}  // namespace spa::geometry
