// glTF export of an avatar. The rig: the canonical (SMPL-X rest pose, subject's shape) mesh, per
// vertex LBSNet skinning weights, the SMPL-X skeleton, vertex colours and part labels
// (spa/export/gltf_export.h), with a motion as a skeletal clip. The baked file: the same mesh
// deformed per key frame exactly as `spa animate --topology fixed` does, as morph targets
// (spa/export/gltf_baked.h).
#pragma once
#include <vector>

#include "spa/body/smplx_model.h"
#include "spa/export/gltf_baked.h"
#include "spa/export/gltf_export.h"
#include "spa/mesh/mesher.h"
#include "spa/pipeline/composite_avatar.h"
#include "spa/pipeline/motion_source.h"

namespace spa::pipeline {

struct ExportOptions {
  mesh::MesherOptions mesher;
  int weight_neighbours = 4;  // K of the inverse-distance transfer of weights and colours to vertices
};

// The rest pose (zero pose, the avatar's mean shape) of the avatar as a subject-shaped params batch (B = 1).
body::SmplxParams rest_params(const CompositeAvatar& avatar, const body::SmplxModel& model);

// The rest-pose surface: points posed to the rest pose and meshed, vertex colours and part labels
// (nearest point's) transferred from the points.
struct RestSurface {
  PosedComposite points;
  Mesh mesh;
  VecXi part_labels;  // [V]
};
RestSurface rest_surface(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options);

// Builds the rig on rest_surface: weights from each component's LBSNet at its template points,
// transferred to the vertices.
exporter::RiggedMesh avatar_rig(const CompositeAvatar& avatar, const body::SmplxModel& model, const ExportOptions& options);

// The motion as a clip for the rig: per frame, the local rotations of the SMPL-X chain on the
// subject's shape (the bone transforms spa poses with, avatar::subject_bone_transforms) and the
// root translation including the frame's transl.
exporter::SkeletalClip motion_clip(const CompositeAvatar& avatar, const body::SmplxModel& model,
                                   const std::vector<MotionFrame>& frames, double fps);
// The same for the shape mean_betas [nb] (the rig's rest joints must be that shape's).
exporter::SkeletalClip motion_clip(const body::SmplxModel& model, const torch::Tensor& mean_betas,
                                   const std::vector<body::SmplxParams>& frames, double fps);

// motion empty: the rig alone (canonical pose); else the rig with motion_clip(frames, fps).
void export_avatar_glb(const CompositeAvatar& avatar, const body::SmplxModel& model, const fs::path& path,
                       const ExportOptions& options, const std::vector<MotionFrame>& motion = {}, double fps = 30);

}  // namespace spa::pipeline
