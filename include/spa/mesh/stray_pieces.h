// Small surface pieces that only some kind of point supports (issue #21): a garment is sewn in
// one piece and a body is one piece, so a small piece apart from the rest that only garment
// points lie on (measured 7-15 mm from the scan), or only body points off the hands (thigh points
// beside a skirt, 2.5-4.9 cm off the surface), is a few points the posing moved off, not a part
// of it. Fingertips the sparse points detach are supported by hand points and stay
// (pipeline::stray_candidates picks the kinds).
// Shapes: N points, V vertices, F faces.
#pragma once
#include <cstdint>
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::mesh {

struct StrayPieceOptions {
  double radius = 0;            // a point supports a piece when it lies within this of a vertex (m, > 0)
  double max_fraction = 0.01;   // only pieces with fewer vertices than this fraction of the largest
};

// Drops every piece (face-connected, not the largest) smaller than max_fraction of the largest
// whose supporting points all have `kind` set (kind [N], 1 = e.g. garment); pieces no point
// supports are left to the mesher's own rules. Returns the number of pieces dropped; m keeps its
// vertex order for the vertices it keeps (normals and colours are re-indexed with them).
int drop_stray_pieces(const MatX3f& points, const std::vector<uint8_t>& kind, const StrayPieceOptions& options,
                      Mesh* m);

}  // namespace spa::mesh
