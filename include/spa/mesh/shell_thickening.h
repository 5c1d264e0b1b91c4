// Thin shells for a coarse Poisson grid: a garment thinner than about two voxels, with the normals
// of its two sides pointing opposite ways, cancels in the splatted divergence and its indicator
// never reaches the iso level, so the sheet is lost or shredded (issue: a 3 mm skirt on 4 mm
// voxels). Before the solve, the points of such sheets are pushed apart along their own normals
// until the sheet is `target` thick; after marching cubes, the mesh vertices are moved back by the
// same displacement, interpolated from the nearby points whose normals agree with the vertex's.
// The topology of the thick sheet (one closed, manifold piece) is kept, the geometry returns to
// the points. A sheet is detected by opposed normals *behind* a point (inside the material); two
// surfaces facing each other across a gap (fingers, thighs) are in front and are left alone,
// except that opposed points nearer in front than `crossed` are the sheet's own other side pushed
// through it (a posed avatar's skirt): they do not hold the point back, and it takes its side's
// averaged push. Sheets are found below `detect` and pushed to `target`, which may be thicker.
// Shapes: N points, V vertices.
#pragma once
#include <cstdint>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::mesh {

struct ShellThickeningOptions {
  double target = 0;        // sheet thickness to reach, metres (> 0)
  double detect = 0;        // only sheets thinner than this are thickened, metres, in (0, target]; 0 = target
                            // (a thicker target than detection keeps 15 mm fingers solid while a 3 mm skirt
                            // gets room for its noise)
  double lateral = 0;       // how far sideways (perpendicular to the normal) the opposite side may lie, metres (> 0)
  double smoothing = 0;     // radius over which offsets are averaged on each side, metres (0 = none)
  float opposed_cos = -0.8f;  // a neighbour is on the opposite side when the normals' cosine is below this
  float gap_share = 0.4f;     // each side of a sheet moves at most this share of the free space in front of it
  // Opposed points less than this far in front of a sheet point are its own other side, crossed
  // over by noise (a posed avatar's two skirt sides, a few mm apart, move independently), not a
  // gap: they do not cap its thickening. Metres, in [0, target); 0 = every opposed point in front
  // is a gap.
  double crossed = 0;
};

struct ShellThickening {
  MatX3f points;            // [N,3] displaced points (points + offset * unit normal)
  MatX3f unit_normals;      // [N,3] the input normals, normalised (undo_thickening reuses them)
  VecXf offset;             // [N] displacement along each point's unit normal, metres (0 = not thin)
  int64_t thin_points = 0;  // points with offset > 0
  double min_thickness = 0; // thinnest sheet found, metres (0 when none)
};

// points / normals [N,3] (normals non-zero, any length). Deterministic; parallel over points.
ShellThickening thicken_thin_shells(const MatX3f& points, const MatX3f& normals, const ShellThickeningOptions& options);

// Moves each vertex of m (which must carry per-vertex normals) back by the offsets of the k
// nearest displaced points whose normals agree with the vertex normal, Gaussian-weighted with
// std `radius`. Vertices with no thin point within `radius` + the largest offset stay. Returns the
// number of vertices moved.
int64_t undo_thickening(const ShellThickening& thick, double radius, Mesh* m);

}  // namespace spa::mesh
