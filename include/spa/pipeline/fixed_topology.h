// Fixed-topology animation: the rest surface's mesh moved per frame by the displacement of its
// nearest avatar points (pose-dependent offsets included), so that a motion is one mesh with
// moving vertices (glTF morph targets) rather than a new surface per frame. Each vertex follows
// the inverse-distance blend of its K nearest rest points' displacements.
#pragma once
#include <vector>

#include "spa/pipeline/export_avatar.h"

namespace spa::pipeline {

struct FixedTopology {
  Mesh mesh;                    // rest mesh with colours
  VecXi part_labels;            // [V]
  MatX3f rest_points;           // [N,3] the avatar's points at rest
  int k = 0;                    // neighbours per vertex
  std::vector<int64_t> index;   // [V*k] point indices
  std::vector<float> weight;    // [V*k] inverse-distance weights, summing to 1 per vertex
};

FixedTopology fixed_topology(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options);

// The mesh's vertices [V,3] for the avatar's points posed to `posed_points` [N,3].
MatX3f fixed_topology_vertices(const FixedTopology& ft, const MatX3f& posed_points);

// The mesh of one frame: fixed_topology_vertices, the rest colours, normals recomputed.
Mesh fixed_topology_frame(const FixedTopology& ft, const MatX3f& posed_points);

// Writes the baked glTF: key frames 0, every, 2 every, ... (and the last) of `frames`, timed at fps.
exporter::BakedReport export_baked_glb(const CompositeAvatar& avatar, const body::SmplxModel& model,
                                       const FixedTopology& ft, const std::vector<MotionFrame>& frames, double fps,
                                       int every, const fs::path& path);

}  // namespace spa::pipeline
