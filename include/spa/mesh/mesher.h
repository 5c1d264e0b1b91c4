// Oriented points -> closed triangle mesh, with selectable backends (docs/ARCHITECTURE.md "mesh").
// Shapes: N points, V vertices, F faces.
//
//   "spectral" (default): our FFT Poisson solver (spa/mesh/spectral_poisson.h) on a grid fitted
//              tightly to the points, plus our marching cubes: closed, edge-manifold, outward; for
//              sparse points the vertices are then projected onto the points (point_projection.h).
//   "open3d":  Open3D's screened Poisson (Kazhdan, PoissonRecon v12) at `depth`; per-vertex
//              density in Mesh::vertex_properties["density"]; optional density trimming.
#pragma once
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::mesh {

struct MesherOptions {
  std::string name = "spectral";  // backend, one of mesher_names()
  int depth = 9;                  // open3d: octree depth
  int resolution = 0;             // spectral: cells along the longest box side; 0 = auto (from the point spacing)
  double trim_quantile = 0;       // open3d: drop vertices whose density is below this quantile (0 = keep all;
                                  // trimming opens the surface)
  bool verbose = false;           // log stage times
  // spectral only:
  double voxel_size = 0;          // metres; overrides resolution when > 0
  double sigma_voxels = -1;       // std of the spectral Gaussian in voxels; < 0 = auto (from the point spacing)
  bool drop_far_components = true;  // remove surface pieces with no input points nearby, and bubbles
  double min_component_fraction = 0.01;  // ... smaller than this fraction of the largest piece (vertices),
  int min_component_points = 3;   // ... unless this many input points lie on them with agreeing normals (a
                                  // fingertip the points detach is kept, a bubble from one flipped normal is not)
  bool density_weights = true;    // weight each normal by the local area per point (uneven sampling)
  int project_to_points = -1;     // move the vertices onto the points' APSS surface (spa/mesh/point_projection.h):
                                  // -1 auto (when the points are sparser than the voxels), 0 off, 1 on
  double shell_voxels = 2.5;      // sheets thinner than this many voxels (opposed normals behind a point) are
                                  // thickened before the solve and thinned back after (spa/mesh/shell_thickening.h);
                                  // 0 = off
  double shell_target_voxels = 4;   // ... thickened to this many voxels (at least shell_voxels)
  double shell_crossed_voxels = 1;  // opposed points this many voxels in front of a sheet point are its other side
                                    // crossed over by noise, not a gap (ShellThickeningOptions::crossed)
  double trim_voxels = 0;         // drop faces farther than this many voxels (or point spacings, the larger) from
                                  // every point: the caps the solve closes holes with (0 = keep the surface closed)
};

struct MesherStats {
  double seconds = 0;                            // wall time of reconstruct_surface
  size_t peak_bytes = 0;                         // peak heap in use above the level at entry
  std::map<std::string, double> stage_seconds;   // per stage, e.g. "splat", "fft", "marching_cubes"
  int grid[3] = {0, 0, 0};                       // spectral: grid size used
  double voxel_size = 0;                         // spectral: metres
  int removed_components = 0;                    // spectral: far components dropped
  bool projected = false;                        // spectral: vertices were projected onto the points
  int64_t trimmed_faces = 0;                     // spectral: faces dropped by trim_voxels
  int64_t thickened_points = 0;                  // spectral: points of thin sheets pushed apart
  double thinnest_sheet = 0;                     // spectral: thinnest sheet found, metres (0 = none)
};

// points [N,3], normals [N,3] (outward; need not be unit length, must be non-zero). Throws spa::Error
// for fewer than kMinPoints points, mismatched shapes, non-finite values, zero normals, points that
// span no volume (all identical), or an unknown backend name (the message lists the valid ones).
// Returns faces counter-clockwise seen from outside and per-vertex normals.
Mesh reconstruct_surface(const MatX3f& points, const MatX3f& normals, const MesherOptions& options = {},
                         MesherStats* stats = nullptr);

constexpr int kMinPoints = 8;

// {"spectral", "open3d"}.
std::vector<std::string> mesher_names();

}  // namespace spa::mesh
