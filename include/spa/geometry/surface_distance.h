// The one implementation of the surface comparison figures (docs/METHOD.md section 9): Chamfer
// distance (CD, mean of the two directions' mean distances, not squared, in mm), CD-MAX, normal
// consistency (NC, mean |cos| between a sample's normal and its match's) and the IoUs. eval's
// mesh metrics (eval::compare_meshes), the mesh benchmarks (compare_surfaces below) and the
// training metrics (train::point_metrics) all build on it. Shapes: N samples, M points, F faces.
#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"
#include "spa/geometry/closest_point.h"
#include "spa/geometry/knn.h"

namespace spa::geometry {

// One direction of a comparison: from samples (with unit normals) to their matches on the other side.
struct OneWayDistance {
  double mean = 0, max = 0;  // metres, not squared
  double nc = 0;             // mean |cos| between a sample's normal and its match's
  int64_t count = 0;         // samples used (those kept)
  Eigen::AlignedBox3f box;   // of the samples used
};

// points [N,3] + normals [N,3] to the nearest point of `to` (normals to_normals [M,3]). keep:
// nullptr or [N] (0 = skip the sample). Queries are multi-threaded; sums run in sample order.
OneWayDistance one_way_to_points(const MatX3f& points, const MatX3f& normals, const KdTree& to, const MatX3f& to_normals,
                                 const std::vector<uint8_t>* keep = nullptr);
// The same to the exact closest point of a surface; to_face_normals [F,3] of its faces.
OneWayDistance one_way_to_surface(const MatX3f& points, const MatX3f& normals, const ClosestPointQuery& to,
                                  const MatX3f& to_face_normals, const std::vector<uint8_t>* keep = nullptr);

struct ChamferFigures {
  double cd_mm = 0;      // (mean a -> b + mean b -> a) / 2, millimetres
  double cd_max_mm = 0;  // (max a -> b + max b -> a) / 2, millimetres
  double nc = 0;         // the two directions' NC averaged
  double a_to_b_mm = 0, b_to_a_mm = 0;  // the two directions of cd_mm
};
ChamferFigures chamfer_figures(const OneWayDistance& a_to_b, const OneWayDistance& b_to_a);

// IoU of two axis-aligned boxes (0 when either is empty).
double box_iou(const Eigen::AlignedBox3f& a, const Eigen::AlignedBox3f& b);
// Bounding box of the rows of vertices [V,3].
Eigen::AlignedBox3f vertex_box(const MatX3f& vertices);

struct VolumeIou {
  double iou = 0;     // on the grid's cell centres
  int64_t cells = 0;  // cells of the dense grid (grid^3), whatever the mask
};
// Volumetric IoU of two closed meshes on the cell centres of a grid x grid x grid lattice over
// their joint bounding box (inside_outside.h). With a mask, only the cells inside it count (the
// mask is evaluated only where either solid is; it must be safe to call concurrently).
VolumeIou volumetric_iou(const Mesh& a, const Mesh& b, int grid,
                         const std::function<bool(const Eigen::Vector3f&)>* mask = nullptr);

// Sample-to-sample comparison of two meshes through n area samples on each (KD-trees on the
// samples; the mesh benchmarks' figures, stream SampleStream::Mt64StdReal, seeds seed and seed + 1).
struct SurfaceDistance {
  double cd_mm = 0;       // (mean pred->gt + mean gt->pred) / 2 nearest-sample distance, millimetres
  double nc = 0;          // mean |cos| between normals of nearest samples, both directions averaged
  double p2s_max_mm = 0;  // largest pred->gt distance
};
SurfaceDistance compare_surfaces(const Mesh& pred, const Mesh& gt, int64_t n = 200000, uint64_t seed = 7);

}  // namespace spa::geometry
