// Surface metrics between a predicted and a ground-truth mesh (docs/METHOD.md section 9, issue #8):
// CD and CD-MAX (point-to-surface distances, not squared, in mm), NC, volumetric IoU and, labelled
// as such, the bounding-box IoU that the authors' code reports under the name "IoU". The protocol
// (samples, seeds, masks) lives here; the figures are geometry/surface_distance.h's.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "spa/core/mesh.h"
#include "spa/core/types.h"

namespace spa::eval {

struct MetricOptions {
  int samples = 10000;  // area-weighted surface samples per mesh (X-Avatar protocol)
  uint64_t seed = 0;    // sampling seed: a rerun gives the same numbers
  int iou_grid = 128;   // cells per axis of the volumetric-IoU grid over the joint bounding box
};

struct SurfaceMetrics {
  double cd_mm = 0;        // (mean d(pred -> gt) + mean d(gt -> pred)) / 2, millimetres
  double cd_max_mm = 0;    // (max d(pred -> gt) + max d(gt -> pred)) / 2, millimetres
  double nc = 0;           // mean |cos| between a sample's face normal and its closest face's normal, both directions
  double iou = 0;          // volumetric IoU on the grid's cell centres
  double bbox_iou = 0;     // IoU of the axis-aligned boxes of the (selected) samples: the authors' "IoU"
  double cd_pred_to_gt_mm = 0, cd_gt_to_pred_mm = 0;  // the two directions of cd_mm
  int64_t pred_samples = 0, gt_samples = 0;          // samples used (after the mask)
  int64_t iou_cells = 0;                             // cells of the dense IoU grid (iou_grid^3), whatever the mask
};

// A region of space, e.g. "nearest posed SMPL-X vertex is a hand vertex". compare_meshes calls it
// from several threads at once, so it must be safe to call concurrently (nearest_vertex_mask is).
using SampleMask = std::function<bool(const Eigen::Vector3f&)>;

// Points whose nearest vertex of `vertices` [V,3] (e.g. the frame's posed SMPL-X body) has
// member[v] true. member.size() must be V. The mask owns a KD-tree over `vertices`.
SampleMask nearest_vertex_mask(const MatX3f& vertices, const std::vector<bool>& member);

// pred, gt: triangle meshes (metres). With a mask, the distance, normal and bounding-box terms
// use only the samples inside it (distances still go to the whole other surface), and the
// volumetric IoU only the grid cells inside it. Throws if a mesh has no area, or if the mask
// leaves no samples on one of the meshes.
SurfaceMetrics compare_meshes(const Mesh& pred, const Mesh& gt, const MetricOptions& options,
                              const SampleMask* mask = nullptr);

}  // namespace spa::eval
